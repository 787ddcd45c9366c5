// A power-loss model under the store for tests (issue 20, sections 1 and 2): a crash-simulating
// SQLite VFS, stacked in-process on the default one the way SQLite's own crash tests do (test6.c),
// and the same model for the files the store handles itself, through its file-ops table
// (storage/file_ops.h: files/<sha256>.<ext> and their temp files, files.lock, backups' .partial
// files and renames, directory fsyncs). One plan and one set of counters for both: "the Nth
// sync" counts SQLite's xSync and the store's fsync() alike, so a crash point falls anywhere
// between a temp file's fsync, the directory's fsync and the commit. The model is ext4's
// data=ordered worst case (as ALICE explores it):
//   - file contents: every write since a file's last sync (xSync, or fsync of any descriptor of
//     it) is volatile. Per file, the synced bytes of each sector are recorded the first time it is
//     written (or truncated away) after a sync. At revert each volatile sector goes back to its
//     synced bytes, or keeps the new ones with probability keep_unsynced (writes reach the platter
//     in any order between syncs), and the file's size likewise.
//   - directory entries: every create (mkostemp, open with O_CREAT of a new file), rename and
//     unlink of the store's since the directory's last fsync is volatile (an fsync of the file
//     itself does not make its name durable). At revert each is undone, newest first, or kept
//     with probability keep_unsynced: a create is removed, a rename moved back (a replaced
//     target comes back with its old bytes), an unlinked file comes back. A call on a name that
//     is not there (an unlink of a missing file) is no directory operation and is not counted.
//     SQLite's own creates and deletes (journal, WAL) stay immediately durable, as before.
//   - crash points: the Nth write, sync or directory operation fails and so does every later
//     call of either layer (the process is dead: nothing more reaches the disk, not even the
//     close's checkpoint).
//   - I/O faults: the Nth write, sync or directory operation fails with an I/O error or a full
//     disk, once, and the caller goes on.
// Syncs do not reach the real disk (the model decides what is durable), which keeps the tests
// fast. Install while no store is open; the VFS becomes the default and the file-ops table the
// store's until uninstall. Not modelled: directories the store creates (state_dir, files/,
// backups/ are taken as durable once made) and descriptors renamed while open.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace fm::storage::test {

enum class Fault : std::uint8_t {
  kNone,
  kCrashAtWrite,
  kCrashAtSync,
  kCrashAtDirOp,
  kIoErrorAtWrite,
  kIoErrorAtSync,
  kFullAtWrite,
  kIoErrorAtDirOp,
  kFullAtDirOp,  // ENOSPC: a create with no room for the entry (a rename or unlink gets it too)
};

struct CrashPlan {
  Fault fault = Fault::kNone;
  std::int64_t at = 0;          // the Nth call (1-based) of the fault's kind, SQLite's and the files' alike
  double keep_unsynced = 0.0;   // power loss: share of volatile sectors and directory operations that persist
  std::uint64_t seed = 1;
};

struct CrashCounts {
  std::int64_t writes = 0, syncs = 0, dir_ops = 0;  // since the plan was set, both layers
  // Which of those writes and syncs were the store's own file calls (their numbers, as `at`).
  std::vector<std::int64_t> file_writes, file_syncs;
  bool crashed = false, fault_fired = false;
};

struct Reverted {
  std::int64_t sectors = 0;       // volatile sectors put back to their synced bytes (both layers)
  std::int64_t file_sectors = 0;  // of which in files the store wrote itself
  std::int64_t dir_ops = 0;       // directory operations undone
};

class CrashVfs {
 public:
  static void install();    // registers "fm-crash" as the default VFS and the crash file-ops table
  static void uninstall();  // the previous default VFS and the plain syscalls again
  static void plan(const CrashPlan& p);  // resets the counters and the volatile records
  static CrashCounts counts();
  // After a crash, with every store of the crashed "process" closed: rewrites the directory tree
  // to what the disk holds (see above), forgets the records and clears the crashed state.
  static Reverted revert();
};

}  // namespace fm::storage::test
