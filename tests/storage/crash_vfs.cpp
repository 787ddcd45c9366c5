#include "tests/storage/crash_vfs.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "storage/file_ops.h"

namespace fm::storage::test {
namespace {

constexpr std::int64_t kSector = 512;  // the smallest unit a disk writes whole

struct Track {
  std::int64_t synced_size = -1;                // -1: not written since the plan
  std::map<std::int64_t, std::string> synced;   // sector index -> its synced bytes (kSector each)
  bool by_files = false;                        // written through the store's file ops
};

using DirId = std::pair<dev_t, ino_t>;

// A directory operation not yet made durable by an fsync of its directory.
struct DirOp {
  enum class Kind : std::uint8_t { kCreate, kRename, kUnlink } kind;
  DirId dir;
  std::string path, to;              // create, unlink: path; rename: path -> to
  std::optional<std::string> bytes;  // unlink: the file's bytes; rename: the replaced target's
  std::optional<Track> track;        // the volatile record of those bytes
};

enum class Call : std::uint8_t { kWrite, kSync, kDirOp };
enum class Outcome : std::uint8_t { kGo, kDead, kIoError, kFull };

struct State {
  std::mutex m;
  sqlite3_vfs* real = nullptr;
  sqlite3_vfs vfs{};
  CrashPlan plan;
  CrashCounts counts;
  std::map<std::string, Track> tracks;  // by path
  std::vector<DirOp> dir_log;           // oldest first
  std::map<int, std::string> fds;       // opened through the file ops: fd -> path
};

State& st() {
  static State s;
  return s;
}

struct ShimFile {
  sqlite3_file base;
  sqlite3_file* real;  // lives right after this struct
  const char* path;    // SQLite keeps the name alive while the file is open; nullptr for temp files
};

sqlite3_file* real_of(sqlite3_file* f) { return reinterpret_cast<ShimFile*>(f)->real; }

// Records the synced bytes of every sector in [from, to) of a file of `size` bytes not yet
// recorded since the last sync. read(buf, offset) reads one sector (short at the end).
template <typename Read>
void remember(Track& t, std::int64_t size, std::int64_t from, std::int64_t to, Read read) {
  if (t.synced_size < 0) t.synced_size = size;
  for (std::int64_t s = from / kSector; s * kSector < to; ++s) {
    if (t.synced.count(s)) continue;
    std::string bytes(static_cast<std::size_t>(kSector), '\0');
    if (s * kSector < size && !read(bytes.data(), s * kSector)) std::abort();
    t.synced[s] = std::move(bytes);
  }
}

void remember(ShimFile* f, std::int64_t from, std::int64_t to) {
  if (f->path == nullptr) return;
  sqlite3_int64 size = 0;
  f->real->pMethods->xFileSize(f->real, &size);
  remember(st().tracks[f->path], size, from, to, [&](char* buf, std::int64_t off) {
    const int rc = f->real->pMethods->xRead(f->real, buf, static_cast<int>(kSector), off);
    return rc == SQLITE_OK || rc == SQLITE_IOERR_SHORT_READ;
  });
}

// Counts the call (a call of the store's file ops when `file`) and says what becomes of it.
Outcome count_call(Call call, bool file) {
  State& s = st();
  if (s.counts.crashed) return Outcome::kDead;
  std::int64_t n = 0;
  switch (call) {
    case Call::kWrite:
      n = ++s.counts.writes;
      if (file) s.counts.file_writes.push_back(n);
      break;
    case Call::kSync:
      n = ++s.counts.syncs;
      if (file) s.counts.file_syncs.push_back(n);
      break;
    case Call::kDirOp: n = ++s.counts.dir_ops; break;
  }
  if (n != s.plan.at || s.counts.fault_fired) return Outcome::kGo;
  struct Effect {
    Call kind;
    Outcome outcome;
  };
  Effect e{Call::kWrite, Outcome::kGo};
  switch (s.plan.fault) {
    case Fault::kNone: return Outcome::kGo;
    case Fault::kCrashAtWrite: e = {Call::kWrite, Outcome::kDead}; break;
    case Fault::kCrashAtSync: e = {Call::kSync, Outcome::kDead}; break;
    case Fault::kCrashAtDirOp: e = {Call::kDirOp, Outcome::kDead}; break;
    case Fault::kIoErrorAtWrite: e = {Call::kWrite, Outcome::kIoError}; break;
    case Fault::kIoErrorAtSync: e = {Call::kSync, Outcome::kIoError}; break;
    case Fault::kFullAtWrite: e = {Call::kWrite, Outcome::kFull}; break;
    case Fault::kIoErrorAtDirOp: e = {Call::kDirOp, Outcome::kIoError}; break;
    case Fault::kFullAtDirOp: e = {Call::kDirOp, Outcome::kFull}; break;
  }
  if (e.kind != call) return Outcome::kGo;
  s.counts.fault_fired = true;
  s.counts.crashed = e.outcome == Outcome::kDead;
  return e.outcome;
}

// SQLite's answer for a call that does not go ahead.
int sqlite_rc(Outcome o, bool is_sync) {
  if (o == Outcome::kFull) return SQLITE_FULL;
  return is_sync ? SQLITE_IOERR_FSYNC : SQLITE_IOERR_WRITE;
}

int x_close(sqlite3_file* f) {
  sqlite3_file* r = real_of(f);
  return r->pMethods != nullptr ? r->pMethods->xClose(r) : SQLITE_OK;
}
int x_read(sqlite3_file* f, void* buf, int n, sqlite3_int64 off) { return real_of(f)->pMethods->xRead(real_of(f), buf, n, off); }
int x_write(sqlite3_file* f, const void* buf, int n, sqlite3_int64 off) {
  std::lock_guard<std::mutex> l(st().m);
  if (const Outcome o = count_call(Call::kWrite, false); o != Outcome::kGo) return sqlite_rc(o, false);
  remember(reinterpret_cast<ShimFile*>(f), off, off + n);
  return real_of(f)->pMethods->xWrite(real_of(f), buf, n, off);
}
int x_truncate(sqlite3_file* f, sqlite3_int64 size) {
  std::lock_guard<std::mutex> l(st().m);
  if (st().counts.crashed) return SQLITE_IOERR_TRUNCATE;
  sqlite3_int64 now = 0;
  real_of(f)->pMethods->xFileSize(real_of(f), &now);
  if (now > size) remember(reinterpret_cast<ShimFile*>(f), size, now);
  else remember(reinterpret_cast<ShimFile*>(f), now, now);  // records the synced size
  return real_of(f)->pMethods->xTruncate(real_of(f), size);
}
int x_sync(sqlite3_file* f, int) {
  std::lock_guard<std::mutex> l(st().m);
  if (const Outcome o = count_call(Call::kSync, false); o != Outcome::kGo) return sqlite_rc(o, true);
  auto* sf = reinterpret_cast<ShimFile*>(f);
  if (sf->path != nullptr) st().tracks.erase(sf->path);  // durable now (the real fsync is skipped)
  return SQLITE_OK;
}
int x_file_size(sqlite3_file* f, sqlite3_int64* size) { return real_of(f)->pMethods->xFileSize(real_of(f), size); }
int x_lock(sqlite3_file* f, int l) { return real_of(f)->pMethods->xLock(real_of(f), l); }
int x_unlock(sqlite3_file* f, int l) { return real_of(f)->pMethods->xUnlock(real_of(f), l); }
int x_check_reserved(sqlite3_file* f, int* out) { return real_of(f)->pMethods->xCheckReservedLock(real_of(f), out); }
int x_file_control(sqlite3_file* f, int op, void* arg) { return real_of(f)->pMethods->xFileControl(real_of(f), op, arg); }
int x_sector_size(sqlite3_file* f) { return real_of(f)->pMethods->xSectorSize(real_of(f)); }
int x_device(sqlite3_file* f) { return real_of(f)->pMethods->xDeviceCharacteristics(real_of(f)); }
int x_shm_map(sqlite3_file* f, int pg, int sz, int extend, void volatile** p) {
  return real_of(f)->pMethods->xShmMap(real_of(f), pg, sz, extend, p);
}
int x_shm_lock(sqlite3_file* f, int off, int n, int flags) { return real_of(f)->pMethods->xShmLock(real_of(f), off, n, flags); }
void x_shm_barrier(sqlite3_file* f) { real_of(f)->pMethods->xShmBarrier(real_of(f)); }
int x_shm_unmap(sqlite3_file* f, int del) { return real_of(f)->pMethods->xShmUnmap(real_of(f), del); }

const sqlite3_io_methods kMethods = {
    2,  // no xFetch: no memory-mapped I/O around the shim
    x_close, x_read, x_write, x_truncate, x_sync, x_file_size, x_lock, x_unlock, x_check_reserved,
    x_file_control, x_sector_size, x_device, x_shm_map, x_shm_lock, x_shm_barrier, x_shm_unmap,
    nullptr, nullptr,
};

int x_open(sqlite3_vfs*, sqlite3_filename name, sqlite3_file* f, int flags, int* out_flags) {
  auto* sf = reinterpret_cast<ShimFile*>(f);
  sf->real = reinterpret_cast<sqlite3_file*>(sf + 1);
  sf->path = name;
  sf->base.pMethods = nullptr;
  const int rc = st().real->xOpen(st().real, name, sf->real, flags, out_flags);
  if (sf->real->pMethods != nullptr) sf->base.pMethods = &kMethods;
  return rc;
}

int x_delete(sqlite3_vfs*, const char* name, int sync_dir) {
  std::lock_guard<std::mutex> l(st().m);
  if (st().counts.crashed) return SQLITE_IOERR_DELETE;
  st().tracks.erase(name);
  return st().real->xDelete(st().real, name, sync_dir);
}

// --- The store's file ops (storage/file_ops.h) -------------------------------------------------
// Plain POSIX underneath; `st().m` held for the bookkeeping. Paths are keyed as SQLite names
// them (absolute, normal).

std::string key_of(const char* path) { return std::filesystem::path(path).lexically_normal().native(); }

bool exists(const std::string& path) {
  struct stat sb {};
  return ::lstat(path.c_str(), &sb) == 0;
}

DirId dir_of(const std::string& path) {
  std::string dir = std::filesystem::path(path).parent_path().native();
  if (dir.empty()) dir = ".";
  struct stat sb {};
  if (::stat(dir.c_str(), &sb) != 0) return {0, 0};
  return {sb.st_dev, sb.st_ino};
}

std::string read_all(const std::string& path) {
  std::string out;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return out;
  char buf[65536];
  ssize_t n;
  while ((n = ::read(fd, buf, sizeof buf)) > 0) out.append(buf, static_cast<std::size_t>(n));
  ::close(fd);
  return out;
}

void write_all_to(const std::string& path, const std::string& bytes) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0 || ::write(fd, bytes.data(), bytes.size()) != static_cast<ssize_t>(bytes.size())) std::abort();
  ::close(fd);
}

// -1 with errno for a call that does not go ahead.
int refuse(Outcome o) {
  errno = o == Outcome::kFull ? ENOSPC : EIO;
  return -1;
}

// Moves the volatile record of `from` to `to` (or drops it when `to` is empty).
std::optional<Track> take_track(const std::string& path) {
  auto it = st().tracks.find(path);
  if (it == st().tracks.end()) return std::nullopt;
  std::optional<Track> t(std::move(it->second));
  st().tracks.erase(it);
  return t;
}

int crash_open(const char* path, int flags, mode_t mode) {
  std::lock_guard<std::mutex> l(st().m);
  State& s = st();
  if (s.counts.crashed) return refuse(Outcome::kDead);
  const std::string key = key_of(path);
  const bool creating = (flags & O_CREAT) != 0 && !exists(key);
  if (creating) {
    if (const Outcome o = count_call(Call::kDirOp, true); o != Outcome::kGo) return refuse(o);
  }
  const int fd = ::open(path, flags, mode);
  if (fd < 0) return -1;
  s.fds[fd] = key;
  if (creating) s.dir_log.push_back(DirOp{DirOp::Kind::kCreate, dir_of(key), key, {}, {}, {}});
  return fd;
}

int crash_mkostemp(char* path_template, int flags) {
  std::lock_guard<std::mutex> l(st().m);
  State& s = st();
  if (const Outcome o = count_call(Call::kDirOp, true); o != Outcome::kGo) return refuse(o);
  const int fd = ::mkostemp(path_template, flags);
  if (fd < 0) return -1;
  const std::string key = key_of(path_template);
  s.fds[fd] = key;
  s.dir_log.push_back(DirOp{DirOp::Kind::kCreate, dir_of(key), key, {}, {}, {}});
  return fd;
}

ssize_t crash_write(int fd, const void* buf, std::size_t n) {
  std::lock_guard<std::mutex> l(st().m);
  State& s = st();
  if (const Outcome o = count_call(Call::kWrite, true); o != Outcome::kGo) return refuse(o);
  if (auto it = s.fds.find(fd); it != s.fds.end()) {
    struct stat sb {};
    const off_t off = ::lseek(fd, 0, SEEK_CUR);
    if (off < 0 || ::fstat(fd, &sb) != 0) return -1;
    Track& t = s.tracks[it->second];
    t.by_files = true;
    remember(t, sb.st_size, off, off + static_cast<std::int64_t>(n), [&](char* b, std::int64_t at) {
      return ::pread(fd, b, static_cast<std::size_t>(kSector), at) >= 0;
    });
  }
  return ::write(fd, buf, n);
}

int crash_fsync(int fd) {
  std::lock_guard<std::mutex> l(st().m);
  State& s = st();
  if (const Outcome o = count_call(Call::kSync, true); o != Outcome::kGo) return refuse(o);
  struct stat sb {};
  if (::fstat(fd, &sb) != 0) return -1;
  if (S_ISDIR(sb.st_mode)) {  // its entries are durable now
    const DirId dir{sb.st_dev, sb.st_ino};
    std::erase_if(s.dir_log, [&](const DirOp& op) { return op.dir == dir; });
  } else if (auto it = s.fds.find(fd); it != s.fds.end()) {
    s.tracks.erase(it->second);  // its contents are durable now (the real fsync is skipped)
  }
  return 0;
}

int crash_close(int fd) {
  std::lock_guard<std::mutex> l(st().m);
  st().fds.erase(fd);
  const int rc = ::close(fd);
  return st().counts.crashed ? refuse(Outcome::kDead) : rc;
}

int crash_rename(const char* from, const char* to, unsigned flags) {
  std::lock_guard<std::mutex> l(st().m);
  State& s = st();
  if (s.counts.crashed) return refuse(Outcome::kDead);
  const std::string src = key_of(from), dst = key_of(to);
  if (!exists(src)) return ::renameat2(AT_FDCWD, from, AT_FDCWD, to, flags);  // fails: no directory operation
  if (const Outcome o = count_call(Call::kDirOp, true); o != Outcome::kGo) return refuse(o);
  DirOp op{DirOp::Kind::kRename, dir_of(dst), src, dst, {}, {}};
  const bool replacing = (flags & RENAME_NOREPLACE) == 0 && exists(dst);
  if (replacing) op.bytes = read_all(dst);
  if (::renameat2(AT_FDCWD, from, AT_FDCWD, to, flags) != 0) return -1;
  if (replacing) op.track = take_track(dst);
  if (auto t = take_track(src)) s.tracks[dst] = std::move(*t);
  s.dir_log.push_back(std::move(op));
  return 0;
}

int crash_unlink(const char* path) {
  std::lock_guard<std::mutex> l(st().m);
  State& s = st();
  if (s.counts.crashed) return refuse(Outcome::kDead);
  const std::string key = key_of(path);
  struct stat sb {};
  if (::lstat(path, &sb) != 0) return ::unlink(path);  // fails: no directory operation
  if (const Outcome o = count_call(Call::kDirOp, true); o != Outcome::kGo) return refuse(o);
  DirOp op{DirOp::Kind::kUnlink, dir_of(key), key, {}, {}, {}};
  if (S_ISREG(sb.st_mode)) op.bytes = read_all(key);
  if (::unlink(path) != 0) return -1;
  op.track = take_track(key);
  s.dir_log.push_back(std::move(op));
  return 0;
}

constexpr FileOps kCrashFileOps = {crash_open, crash_mkostemp, crash_write, crash_fsync,
                                   crash_close, crash_rename, crash_unlink};

// Undoes one volatile directory operation on the real tree; false if nothing was left to undo
// (a later operation that was kept took its place).
bool undo(DirOp& op) {
  State& s = st();
  switch (op.kind) {
    case DirOp::Kind::kCreate:
      if (!exists(op.path)) return false;
      if (::unlink(op.path.c_str()) != 0) std::abort();
      s.tracks.erase(op.path);
      return true;
    case DirOp::Kind::kRename:
      if (!exists(op.to) || exists(op.path)) return false;
      if (::rename(op.to.c_str(), op.path.c_str()) != 0) std::abort();
      if (auto t = take_track(op.to)) s.tracks[op.path] = std::move(*t);
      if (op.bytes) write_all_to(op.to, *op.bytes);
      if (op.track) s.tracks[op.to] = std::move(*op.track);
      return true;
    case DirOp::Kind::kUnlink:
      if (!op.bytes || exists(op.path)) return false;
      write_all_to(op.path, *op.bytes);
      if (op.track) s.tracks[op.path] = std::move(*op.track);
      return true;
  }
  return false;
}

}  // namespace

void CrashVfs::install() {
  State& s = st();
  std::lock_guard<std::mutex> l(s.m);
  if (s.real != nullptr) return;
  s.real = sqlite3_vfs_find(nullptr);
  s.vfs = *s.real;
  s.vfs.zName = "fm-crash";
  s.vfs.szOsFile = static_cast<int>(sizeof(ShimFile)) + s.real->szOsFile;
  s.vfs.pNext = nullptr;
  s.vfs.xOpen = x_open;
  s.vfs.xDelete = x_delete;
  if (sqlite3_vfs_register(&s.vfs, 1) != SQLITE_OK) std::abort();
  set_file_ops(&kCrashFileOps);
}

void CrashVfs::uninstall() {
  State& s = st();
  std::lock_guard<std::mutex> l(s.m);
  if (s.real == nullptr) return;
  set_file_ops(nullptr);
  sqlite3_vfs_unregister(&s.vfs);
  sqlite3_vfs_register(s.real, 1);
  s.real = nullptr;
}

void CrashVfs::plan(const CrashPlan& p) {
  State& s = st();
  std::lock_guard<std::mutex> l(s.m);
  s.plan = p;
  s.counts = {};
  s.tracks.clear();
  s.dir_log.clear();
}

CrashCounts CrashVfs::counts() {
  std::lock_guard<std::mutex> l(st().m);
  return st().counts;
}

Reverted CrashVfs::revert() {
  State& s = st();
  std::lock_guard<std::mutex> l(s.m);
  std::mt19937_64 rng(s.plan.seed);
  std::bernoulli_distribution keep(s.plan.keep_unsynced);
  Reverted out;
  // Plain POSIX here: every store of the crashed process is closed (no locks to lose).
  // Names first, newest first, then the contents of whatever each name holds now.
  for (auto op = s.dir_log.rbegin(); op != s.dir_log.rend(); ++op) {
    if (keep(rng)) continue;
    out.dir_ops += undo(*op) ? 1 : 0;
  }
  for (auto& [path, t] : s.tracks) {
    if (t.synced_size < 0) continue;
    const int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
    if (fd < 0) continue;  // deleted since
    std::int64_t size = static_cast<std::int64_t>(::lseek(fd, 0, SEEK_END));
    std::int64_t kept_end = t.synced_size;
    for (auto& [sector, bytes] : t.synced) {
      if (keep(rng)) {
        kept_end = std::max(kept_end, std::min(size, (sector + 1) * kSector));
        continue;
      }
      if (::pwrite(fd, bytes.data(), bytes.size(), sector * kSector) != static_cast<ssize_t>(bytes.size())) std::abort();
      ++out.sectors;
      out.file_sectors += t.by_files ? 1 : 0;
    }
    if (::ftruncate(fd, kept_end) != 0) std::abort();
    ::close(fd);
  }
  s.tracks.clear();
  s.dir_log.clear();
  s.fds.clear();
  s.counts.crashed = false;
  return out;
}

}  // namespace fm::storage::test
