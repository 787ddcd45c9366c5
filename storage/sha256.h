// SHA-256 (FIPS 180-4): the content address of the scan files in the state directory and the
// fingerprint of the model files a scan used.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace fm::storage {

// Incremental SHA-256 [FIPS 180-4, section 6.2]: update() any number of times, then digest()
// once. Byte order is fixed by the standard, so the result is the same on any host.
// Allocates: no. Thread-safety: one object per thread; distinct objects are independent.
class Sha256 {
 public:
  Sha256() noexcept;
  void update(std::string_view bytes) noexcept;
  // Pads and returns the 32-byte digest. Pre: called once; the object is spent afterwards.
  std::array<std::uint8_t, 32> digest() noexcept;

 private:
  void compress(const std::uint8_t* block) noexcept;

  std::array<std::uint32_t, 8> h_{};
  std::array<std::uint8_t, 64> buffer_{};
  std::size_t buffered_ = 0;
  std::uint64_t total_bytes_ = 0;
};

// A digest as 64 lower-case hex digits. Allocates: the result.
std::string to_hex(const std::array<std::uint8_t, 32>& digest);

// SHA-256 of `bytes` as 64 lower-case hex digits. Cost O(bytes). Allocates: the result.
// Thread-safe: yes (pure). Tested against the NIST example vectors.
std::string sha256_hex(std::string_view bytes);

// True iff `s` is exactly 64 lower-case hex digits (what sha256_hex() returns).
bool is_sha256_hex(std::string_view s) noexcept;

}  // namespace fm::storage
