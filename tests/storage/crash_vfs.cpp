#include "tests/storage/crash_vfs.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <string>

namespace fm::storage::test {
namespace {

constexpr std::int64_t kSector = 512;  // the smallest unit a disk writes whole

struct Track {
  std::int64_t synced_size = -1;                // -1: not written since the plan
  std::map<std::int64_t, std::string> synced;   // sector index -> its synced bytes (kSector each)
};

struct State {
  std::mutex m;
  sqlite3_vfs* real = nullptr;
  sqlite3_vfs vfs{};
  CrashPlan plan;
  CrashCounts counts;
  std::map<std::string, Track> tracks;  // by path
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

// Records the synced bytes of every sector in [from, to) not yet recorded since the last sync.
void remember(ShimFile* f, std::int64_t from, std::int64_t to) {
  if (f->path == nullptr) return;
  Track& t = st().tracks[f->path];
  sqlite3_int64 size = 0;
  f->real->pMethods->xFileSize(f->real, &size);
  if (t.synced_size < 0) t.synced_size = size;
  for (std::int64_t s = from / kSector; s * kSector < to; ++s) {
    if (t.synced.count(s)) continue;
    std::string bytes(static_cast<std::size_t>(kSector), '\0');
    if (s * kSector < size) {
      const int rc = f->real->pMethods->xRead(f->real, bytes.data(), static_cast<int>(kSector), s * kSector);
      if (rc != SQLITE_OK && rc != SQLITE_IOERR_SHORT_READ) std::abort();
    }
    t.synced[s] = std::move(bytes);
  }
}

// Counts the call; returns the error code to give instead of doing it, or SQLITE_OK.
int fault_for(bool is_sync) {
  State& s = st();
  if (s.counts.crashed) return is_sync ? SQLITE_IOERR_FSYNC : SQLITE_IOERR_WRITE;
  const std::int64_t n = is_sync ? ++s.counts.syncs : ++s.counts.writes;
  if (n != s.plan.at || s.counts.fault_fired) return SQLITE_OK;
  switch (s.plan.fault) {
    case Fault::kCrashAtWrite:
      if (is_sync) return SQLITE_OK;
      s.counts.crashed = s.counts.fault_fired = true;
      return SQLITE_IOERR_WRITE;
    case Fault::kCrashAtSync:
      if (!is_sync) return SQLITE_OK;
      s.counts.crashed = s.counts.fault_fired = true;
      return SQLITE_IOERR_FSYNC;
    case Fault::kIoErrorAtWrite:
      if (is_sync) return SQLITE_OK;
      s.counts.fault_fired = true;
      return SQLITE_IOERR_WRITE;
    case Fault::kIoErrorAtSync:
      if (!is_sync) return SQLITE_OK;
      s.counts.fault_fired = true;
      return SQLITE_IOERR_FSYNC;
    case Fault::kFullAtWrite:
      if (is_sync) return SQLITE_OK;
      s.counts.fault_fired = true;
      return SQLITE_FULL;
    case Fault::kNone: return SQLITE_OK;
  }
  return SQLITE_OK;
}

int x_close(sqlite3_file* f) {
  sqlite3_file* r = real_of(f);
  return r->pMethods != nullptr ? r->pMethods->xClose(r) : SQLITE_OK;
}
int x_read(sqlite3_file* f, void* buf, int n, sqlite3_int64 off) { return real_of(f)->pMethods->xRead(real_of(f), buf, n, off); }
int x_write(sqlite3_file* f, const void* buf, int n, sqlite3_int64 off) {
  std::lock_guard<std::mutex> l(st().m);
  if (const int rc = fault_for(false); rc != SQLITE_OK) return rc;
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
  if (const int rc = fault_for(true); rc != SQLITE_OK) return rc;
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
}

void CrashVfs::uninstall() {
  State& s = st();
  std::lock_guard<std::mutex> l(s.m);
  if (s.real == nullptr) return;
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
}

CrashCounts CrashVfs::counts() {
  std::lock_guard<std::mutex> l(st().m);
  return st().counts;
}

std::int64_t CrashVfs::revert() {
  State& s = st();
  std::lock_guard<std::mutex> l(s.m);
  std::mt19937_64 rng(s.plan.seed);
  std::bernoulli_distribution keep(s.plan.keep_unsynced);
  std::int64_t reverted = 0;
  for (auto& [path, t] : s.tracks) {
    if (t.synced_size < 0) continue;
    // Plain POSIX here: every connection of the crashed process is closed (no locks to lose).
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
      ++reverted;
    }
    if (::ftruncate(fd, kept_end) != 0) std::abort();
    ::close(fd);
  }
  s.tracks.clear();
  s.counts.crashed = false;
  return reverted;
}

}  // namespace fm::storage::test
