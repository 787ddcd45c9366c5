// A crash-simulating SQLite VFS for tests (issue 20, sections 1 and 2), stacked in-process on the
// default one the way SQLite's own crash tests do (test6.c):
//   - power loss: every write since a file's last xSync is volatile. The shim records, per file,
//     the synced bytes of each sector the first time it is written (or truncated away) after a
//     sync. At a crash point (the Nth write or the Nth sync) the shim fails that call and every
//     later one (the process is dead: nothing more reaches the disk, not even the close's
//     checkpoint); revert() then puts each volatile sector back to its synced bytes, or keeps
//     the new bytes with probability keep_unsynced (the disk wrote some of them: writes reach
//     the platter in any order between syncs), and the file's size likewise.
//   - I/O faults: the Nth write or sync fails with an I/O error or a full disk, once, and the
//     connection goes on.
// Syncs do not reach the real disk (the model decides what is durable), which keeps the tests
// fast. Install while no connection is open; the VFS becomes the default until uninstall.
#pragma once

#include <cstdint>
#include <random>
#include <string>

namespace fm::storage::test {

enum class Fault : std::uint8_t { kNone, kCrashAtWrite, kCrashAtSync, kIoErrorAtWrite, kIoErrorAtSync, kFullAtWrite };

struct CrashPlan {
  Fault fault = Fault::kNone;
  std::int64_t at = 0;          // the Nth call (1-based) of the fault's kind
  double keep_unsynced = 0.0;   // power loss: share of volatile sectors that still reach the disk
  std::uint64_t seed = 1;
};

struct CrashCounts {
  std::int64_t writes = 0, syncs = 0;  // since the plan was set
  bool crashed = false, fault_fired = false;
};

class CrashVfs {
 public:
  static void install();    // registers "fm-crash" as the default VFS
  static void uninstall();  // the previous default again
  static void plan(const CrashPlan& p);  // resets the counters and the volatile records
  static CrashCounts counts();
  // After a crash, with every connection of the crashed "process" closed: rewrites the files to
  // what the disk holds (see above), forgets the records and clears the crashed state.
  // Returns the number of sectors reverted.
  static std::int64_t revert();
};

}  // namespace fm::storage::test
