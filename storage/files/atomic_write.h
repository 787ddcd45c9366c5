// Whole-file I/O shared by the file formats in storage/files: an atomic replace for
// writers and a size-capped read for readers. POSIX only (Linux host and board).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "algo/core/result.h"

namespace fm {

// Replaces `path` with exactly `bytes`, atomically: writes "<path>.tmp-<pid>" in the same
// directory, fsyncs it, renames it over `path`, then fsyncs the directory (best effort).
// Readers see either the old file or the new one, never a partial file. On failure the temp
// file is removed, an existing `path` is left untouched, and the result is a kIo error whose
// one-line message names the path, the failed step and strerror.
// Thread-safety: concurrent writers of the *same* path in one process must serialise (they
// would share the temp name); different paths are independent. Allocates: the temp name.
[[nodiscard]] Status write_file_atomic(const std::filesystem::path& path, std::string_view bytes);

// Reads the whole regular file at `path`. Errors: kIo (cannot open/read, not a regular file;
// message has strerror), kOutOfRange (file is larger than `max_bytes`; checked before the
// buffer is allocated). Allocates: the returned string (at most max_bytes).
[[nodiscard]] Result<std::string> read_file_limited(const std::filesystem::path& path, std::uintmax_t max_bytes);

}  // namespace fm
