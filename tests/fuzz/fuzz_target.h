// One fuzz target per parser of outside data (README.md "Fuzzing").
//
// FM_FUZZ_TARGET(name) { ... } defines the target's body over (data, size). Built with clang and
// -fsanitize=fuzzer (FM_FUZZ=ON, build/fuzz) it is the program's LLVMFuzzerTestOneInput; built
// by the normal build with FM_FUZZ_REPLAY it becomes a GoogleTest case FuzzReplay.<name> that
// feeds every file of tests/fuzz/corpus/<name>/ and tests/fuzz/regressions/<name>/ to the body
// (fm_test_fuzz_replay: all targets in one binary). A body returns 0; it traps (FM_FUZZ_CHECK)
// when a parser breaks a promise of its header, which the fuzzer reports as a crash.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

namespace fm::fuzz {

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

[[noreturn]] inline void check_failed(const char* what, const char* file, int line) {
  std::fprintf(stderr, "%s:%d: fuzz check failed: %s\n", file, line, what);
  std::abort();
}

// The headers promise one-line error messages (they end up in logs and replies).
inline bool one_line(std::string_view message) {
  return !message.empty() && message.find('\n') == std::string_view::npos;
}

// The bytes with their last 8 replaced by the FNV-1a hash (little-endian) of all before, as
// the model files end: lets a fuzzer past the hash check to the content checks.
inline std::string with_fnv1a_tail(std::string_view b) {
  std::string out(b);
  if (out.size() < 8) return out;
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < out.size() - 8; ++i) {
    h ^= static_cast<unsigned char>(out[i]);
    h *= 1099511628211ull;
  }
  for (std::size_t k = 0; k < 8; ++k) out[out.size() - 8 + k] = static_cast<char>(h >> (8 * k));
  return out;
}

using TargetFn = int (*)(const std::uint8_t*, std::size_t);
// Replay only (replay_main.cpp): runs fn on every file of the target's two directories;
// the number of files run (0 = the corpus is missing, a failure).
int replay_target(const char* name, TargetFn fn);

}  // namespace fm::fuzz

#define FM_FUZZ_CHECK(cond) \
  ((cond) ? static_cast<void>(0) : ::fm::fuzz::check_failed(#cond, __FILE__, __LINE__))

#ifdef FM_FUZZ_REPLAY
#include <gtest/gtest.h>
#define FM_FUZZ_TARGET(name)                                                              \
  static int fm_fuzz_##name(const std::uint8_t* data, std::size_t size);                  \
  TEST(FuzzReplay, name) { EXPECT_GT(::fm::fuzz::replay_target(#name, &fm_fuzz_##name), 0); } \
  static int fm_fuzz_##name(const std::uint8_t* data, std::size_t size)
#else
#define FM_FUZZ_TARGET(name) \
  extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
#endif
