// fm::Result<T>: a value or an Error, for expected failures (STYLE G10).
// Bugs use FM_ASSERT (algo/core/assert.h); exceptions never cross our headers.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <variant>

namespace fm {

enum class ErrorCode : std::uint8_t {
  kInvalidArgument,   // caller passed something that cannot be used
  kParse,             // malformed input file or message
  kIo,                // the OS refused (open, read, write)
  kUnsupported,       // valid input that we do not handle (say so, never guess)
  kOutOfRange,        // a size or value beyond a stated limit
  kNotFound,          // a thing the input should contain is absent
  kBoundaryTooClose,  // a measurement's sphere or disk reaches the mesh boundary
  kNumerical,         // a computation failed (degenerate geometry, no convergence)
  kCorrupt,           // stored data failed its integrity check (database quick_check, file hash)
};

const char* error_code_name(ErrorCode code) noexcept;

struct Error {
  ErrorCode code;
  std::string message;  // one line, no trailing newline, says what and where
};

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}          // NOLINT(google-explicit-constructor)
  Result(Error error) : v_(std::move(error)) {}      // NOLINT(google-explicit-constructor)

  bool ok() const noexcept { return v_.index() == 0; }
  explicit operator bool() const noexcept { return ok(); }

  T& value() & { return std::get<0>(v_); }
  const T& value() const& { return std::get<0>(v_); }
  T&& value() && { return std::get<0>(std::move(v_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

  const Error& error() const& { return std::get<1>(v_); }
  Error&& error() && { return std::get<1>(std::move(v_)); }

 private:
  std::variant<T, Error> v_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : error_(std::move(error)), ok_(false) {}  // NOLINT(google-explicit-constructor)

  bool ok() const noexcept { return ok_; }
  explicit operator bool() const noexcept { return ok_; }
  const Error& error() const& { return error_; }
  Error&& error() && { return std::move(error_); }

 private:
  Error error_{ErrorCode::kInvalidArgument, {}};
  bool ok_ = true;
};

using Status = Result<void>;

inline Error make_error(ErrorCode code, std::string message) { return Error{code, std::move(message)}; }

}  // namespace fm
