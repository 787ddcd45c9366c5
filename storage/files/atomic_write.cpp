#include "storage/files/atomic_write.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <exception>
#include <system_error>

namespace fm {
namespace {

// Owns a file descriptor; close errors that matter are checked via release().
class Fd {
 public:
  explicit Fd(int fd) noexcept : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const noexcept { return fd_; }
  int release() noexcept {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }

 private:
  int fd_;
};

std::string quoted(const std::filesystem::path& path) {
  std::string out(1, '\'');  // not "'" + string&&: g++ 12 -O2 gives a false -Wrestrict (PR 105651)
  out += path.native();
  out += '\'';
  return out;
}

Error write_error(const std::filesystem::path& path, const std::string& step, int err) {
  return make_error(ErrorCode::kIo,
                    "cannot write " + quoted(path) + ": " + step + ": " + std::generic_category().message(err));
}

Error read_error(const std::filesystem::path& path, const std::string& step, int err) {
  return make_error(ErrorCode::kIo,
                    "cannot read " + quoted(path) + ": " + step + ": " + std::generic_category().message(err));
}

// Returns 0 or the errno of the failed write().
int write_all(int fd, std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno;
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
  return 0;
}

// Writes, fsyncs and closes `fd`. Returns the failed step (empty on success); sets err.
std::string fill_and_sync(Fd& fd, std::string_view bytes, int& err) {
  err = write_all(fd.get(), bytes);
  if (err != 0) return "write";
  if (::fsync(fd.get()) != 0) {
    err = errno;
    return "fsync";
  }
  if (::close(fd.release()) != 0) {
    err = errno;
    return "close";
  }
  return {};
}

// Makes the rename durable. Best effort: the new file is already in place, and some
// filesystems refuse fsync on directories.
void sync_parent_directory(const std::filesystem::path& path) noexcept {
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : ".";
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  (void)::fsync(fd);
  ::close(fd);
}

Status write_atomic_impl(const std::filesystem::path& path, std::string_view bytes) {
  std::filesystem::path tmp = path;
  tmp += ".tmp-" + std::to_string(::getpid());
  Fd fd(::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0644));
  if (fd.get() < 0) return write_error(path, "create " + quoted(tmp), errno);
  int err = 0;
  std::string step = fill_and_sync(fd, bytes, err);
  if (step.empty() && ::rename(tmp.c_str(), path.c_str()) != 0) {
    err = errno;
    step = "rename";
  }
  if (!step.empty()) {
    ::unlink(tmp.c_str());  // we created it; the target was never touched
    return write_error(path, step + " " + quoted(tmp), err);
  }
  sync_parent_directory(path);
  return {};
}

Result<std::string> read_fd(Fd& fd, const std::filesystem::path& path, std::size_t size) {
  std::string out(size, '\0');
  std::size_t got = 0;
  while (got < size) {
    const ssize_t n = ::read(fd.get(), out.data() + got, size - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return read_error(path, "read", errno);
    if (n == 0) break;  // the file shrank since fstat: keep what is there
    got += static_cast<std::size_t>(n);
  }
  out.resize(got);
  return out;
}

Result<std::string> read_limited_impl(const std::filesystem::path& path, std::uintmax_t max_bytes) {
  Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) return read_error(path, "open", errno);
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0) return read_error(path, "fstat", errno);
  if (!S_ISREG(st.st_mode)) {
    return make_error(ErrorCode::kIo, "cannot read " + quoted(path) + ": not a regular file");
  }
  const auto size = static_cast<std::uintmax_t>(st.st_size);
  if (size > max_bytes) {
    return make_error(ErrorCode::kOutOfRange, "cannot read " + quoted(path) + ": file is " + std::to_string(size) +
                                                  " bytes, which exceeds the limit of " + std::to_string(max_bytes));
  }
  return read_fd(fd, path, static_cast<std::size_t>(size));
}

}  // namespace

Status write_file_atomic(const std::filesystem::path& path, std::string_view bytes) {
  try {
    return write_atomic_impl(path, bytes);
  } catch (const std::exception& e) {  // bad_alloc building names: report, never throw
    return make_error(ErrorCode::kIo, "cannot write " + path.native() + ": " + e.what());
  }
}

Result<std::string> read_file_limited(const std::filesystem::path& path, std::uintmax_t max_bytes) {
  try {
    return read_limited_impl(path, max_bytes);
  } catch (const std::exception& e) {
    return make_error(ErrorCode::kIo, "cannot read " + path.native() + ": " + e.what());
  }
}

}  // namespace fm
