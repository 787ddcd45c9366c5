// The content-addressed scan files of a state directory (files/<sha256>.<ext>) and the lock
// that keeps file clean-up away from a save in progress. Internal to storage/.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "algo/core/result.h"

namespace fm::storage {

// An open file descriptor, closed on destruction (through file_ops(), storage/file_ops.h).
class UniqueFd {
 public:
  UniqueFd() noexcept = default;
  explicit UniqueFd(int fd) noexcept : fd_(fd) {}
  UniqueFd(UniqueFd&& o) noexcept : fd_(o.release()) {}
  UniqueFd& operator=(UniqueFd&& o) noexcept;
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  ~UniqueFd();
  int get() const noexcept { return fd_; }
  int release() noexcept {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }

 private:
  int fd_ = -1;
};

// flock(2) on the state directory's lock file. save_scan holds it shared from its first file
// write to its commit; whoever deletes files (open's orphan clean-up, delete_user) holds it
// exclusive, so a file written but not yet referenced is never taken for an orphan. flock
// locks belong to the open file description, so two stores in one process exclude each other.
class FileLock {
 public:
  enum class Mode : std::uint8_t { kShared, kExclusive };
  FileLock() noexcept = default;
  // Blocks until the lock is granted (EINTR retried). kIo on any other failure.
  static Result<FileLock> acquire(int fd, Mode mode, std::string_view where);
  // Returns an unheld FileLock (held() == false) instead of waiting.
  static Result<FileLock> try_acquire(int fd, Mode mode, std::string_view where);
  FileLock(FileLock&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  FileLock& operator=(FileLock&&) = delete;
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  ~FileLock();  // unlocks
  bool held() const noexcept { return fd_ >= 0; }

 private:
  explicit FileLock(int fd) noexcept : fd_(fd) {}
  int fd_ = -1;
};

// Makes sure `dir`/<hash>.<ext> holds exactly `bytes` (hash = sha256_hex(bytes)): an existing
// file with that content is kept; otherwise the bytes go to a temp file ".tmp-XXXXXX" in `dir`
// (mode 0600), which is fsynced and renamed over the name. The caller fsyncs `dir` afterwards
// (sync_directory) to make the rename durable. kIo on failure (the temp file is removed).
Status put_content_file(const std::filesystem::path& dir, const std::string& hash, std::string_view ext,
                        std::string_view bytes);

// SHA-256 hex of the file at `path`, read in chunks. kNotFound if it does not exist, kIo if
// it cannot be read.
Result<std::string> hash_file(const std::filesystem::path& path);

// fsync of a directory (after renames or unlinks in it). kIo on failure.
Status sync_directory(const std::filesystem::path& dir);

// fsync of a regular file. kIo on failure.
Status sync_file(const std::filesystem::path& path);

// "'<path>'": paths in messages.
std::string quote_path(const std::filesystem::path& path);

// "<what>: <strerror(err)>".
std::string with_errno(std::string what, int err);

}  // namespace fm::storage
