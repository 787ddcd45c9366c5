// The store's own file-system calls, through one table of function pointers: what SQLite's VFS is
// to the database, this is to the files the store handles itself (files/<sha256>.<ext> and their
// temp files, files.lock, the backups' .partial files and renames, the directory fsyncs).
// Production uses the plain syscalls (the default table); the power-loss test installs a table
// that keeps unsynced writes and directory operations apart and throws them away at a simulated
// crash (tests/storage/crash_vfs.h). Reads of files are not in the table beyond their open().
// Internal to storage/: not part of measurement_store.h's API.
#pragma once

#include <sys/types.h>

#include <cstddef>

namespace fm::storage {

// Each entry behaves as the syscall of its name: -1 (or a negative count) with errno on failure.
struct FileOps {
  int (*open)(const char* path, int flags, mode_t mode);  // files and directories (O_DIRECTORY)
  int (*mkostemp)(char* path_template, int flags);
  ssize_t (*write)(int fd, const void* buf, std::size_t n);
  int (*fsync)(int fd);  // a file (its data) or a directory (its entries)
  int (*close)(int fd);
  // renameat2(AT_FDCWD, from, AT_FDCWD, to, flags): 0 replaces `to`, RENAME_NOREPLACE does not.
  int (*rename)(const char* from, const char* to, unsigned flags);
  int (*unlink)(const char* path);
};

// The table in use: the plain syscalls unless set_file_ops installed another.
const FileOps& file_ops() noexcept;

// Installs `ops` (kept by pointer, must outlive its use); nullptr restores the plain syscalls.
// For tests: install while no store is open.
void set_file_ops(const FileOps* ops) noexcept;

}  // namespace fm::storage
