#include "storage/file_ops.h"

#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include <atomic>

namespace fm::storage {
namespace {

int posix_open(const char* path, int flags, mode_t mode) { return ::open(path, flags, mode); }
int posix_mkostemp(char* path_template, int flags) { return ::mkostemp(path_template, flags); }
ssize_t posix_write(int fd, const void* buf, std::size_t n) { return ::write(fd, buf, n); }
int posix_fsync(int fd) { return ::fsync(fd); }
int posix_close(int fd) { return ::close(fd); }
int posix_rename(const char* from, const char* to, unsigned flags) {
  return ::renameat2(AT_FDCWD, from, AT_FDCWD, to, flags);
}
int posix_unlink(const char* path) { return ::unlink(path); }

constexpr FileOps kPosix = {posix_open, posix_mkostemp, posix_write, posix_fsync,
                            posix_close, posix_rename, posix_unlink};

std::atomic<const FileOps*> g_ops{&kPosix};

}  // namespace

const FileOps& file_ops() noexcept { return *g_ops.load(std::memory_order_acquire); }

void set_file_ops(const FileOps* ops) noexcept { g_ops.store(ops != nullptr ? ops : &kPosix, std::memory_order_release); }

}  // namespace fm::storage
