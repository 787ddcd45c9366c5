#include "storage/content_files.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <system_error>

#include "storage/file_ops.h"
#include "storage/sha256.h"

namespace fm::storage {
namespace {

Error io_error(std::string what, int err) { return make_error(ErrorCode::kIo, with_errno("store: " + what, err)); }

// Returns 0 or the errno of the failed write().
int write_all(int fd, std::string_view bytes) noexcept {
  while (!bytes.empty()) {
    const ssize_t n = file_ops().write(fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno;
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
  return 0;
}

Result<FileLock> lock_impl(int fd, FileLock::Mode mode, bool wait, std::string_view where,
                           FileLock (*make)(int)) {
  const int op = (mode == FileLock::Mode::kShared ? LOCK_SH : LOCK_EX) | (wait ? 0 : LOCK_NB);
  while (::flock(fd, op) != 0) {
    if (errno == EINTR) continue;
    if (!wait && errno == EWOULDBLOCK) return FileLock();
    return io_error("lock " + std::string(where), errno);
  }
  return make(fd);
}

}  // namespace

std::string quote_path(const std::filesystem::path& path) {
  std::string out(1, '\'');
  out += path.native();
  out += '\'';
  return out;
}

std::string with_errno(std::string what, int err) {
  what += ": ";
  what += std::generic_category().message(err);
  return what;
}

UniqueFd& UniqueFd::operator=(UniqueFd&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) file_ops().close(fd_);
    fd_ = o.release();
  }
  return *this;
}

UniqueFd::~UniqueFd() {
  if (fd_ >= 0) file_ops().close(fd_);
}

Result<FileLock> FileLock::acquire(int fd, Mode mode, std::string_view where) {
  return lock_impl(fd, mode, true, where, [](int f) { return FileLock(f); });
}

Result<FileLock> FileLock::try_acquire(int fd, Mode mode, std::string_view where) {
  return lock_impl(fd, mode, false, where, [](int f) { return FileLock(f); });
}

FileLock::~FileLock() {
  if (fd_ >= 0) ::flock(fd_, LOCK_UN);
}

Result<std::string> hash_file(const std::filesystem::path& path) {
  UniqueFd fd(file_ops().open(path.c_str(), O_RDONLY | O_CLOEXEC, 0));
  if (fd.get() < 0) {
    if (errno == ENOENT) return make_error(ErrorCode::kNotFound, "store: file " + quote_path(path) + " is missing");
    return io_error("open " + quote_path(path), errno);
  }
  Sha256 sha;
  std::array<char, 65536> buf{};
  for (;;) {
    const ssize_t n = ::read(fd.get(), buf.data(), buf.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return io_error("read " + quote_path(path), errno);
    if (n == 0) break;
    sha.update(std::string_view(buf.data(), static_cast<std::size_t>(n)));
  }
  return to_hex(sha.digest());
}

Status put_content_file(const std::filesystem::path& dir, const std::string& hash, std::string_view ext,
                        std::string_view bytes) {
  std::filesystem::path final_path = dir / (hash + "." + std::string(ext));
  if (auto existing = hash_file(final_path); existing && *existing == hash) return {};  // reuse
  std::string tmp = (dir / ".tmp-XXXXXX").native();
  const FileOps& ops = file_ops();
  UniqueFd fd(ops.mkostemp(tmp.data(), O_CLOEXEC));  // mode 0600: face meshes are biometric data
  if (fd.get() < 0) return io_error("create a temp file in " + quote_path(dir), errno);
  auto fail = [&](const char* step, int err) {
    ops.unlink(tmp.c_str());
    return io_error(std::string(step) + " " + quote_path(tmp) + " for " + quote_path(final_path), err);
  };
  if (const int err = write_all(fd.get(), bytes); err != 0) return fail("write", err);
  if (ops.fsync(fd.get()) != 0) return fail("fsync", errno);
  if (ops.close(fd.release()) != 0) return fail("close", errno);
  if (ops.rename(tmp.c_str(), final_path.c_str(), 0) != 0) return fail("rename", errno);
  return {};
}

Status sync_directory(const std::filesystem::path& dir) {
  UniqueFd fd(file_ops().open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC, 0));
  if (fd.get() < 0) return io_error("open directory " + quote_path(dir), errno);
  if (file_ops().fsync(fd.get()) != 0) return io_error("fsync directory " + quote_path(dir), errno);
  return {};
}

Status sync_file(const std::filesystem::path& path) {
  UniqueFd fd(file_ops().open(path.c_str(), O_RDONLY | O_CLOEXEC, 0));
  if (fd.get() < 0) return io_error("open " + quote_path(path), errno);
  if (file_ops().fsync(fd.get()) != 0) return io_error("fsync " + quote_path(path), errno);
  return {};
}

}  // namespace fm::storage
