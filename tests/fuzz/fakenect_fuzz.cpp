// A fakenect recording (drivers/depth/fakenect_recording.h ReplaySource: INDEX.txt, the depth
// frame files, the accelerometer dumps and the sidecar), read from a directory as the daemon
// and the CLI read it. The input is the directory's files, each after a line "==> NAME <==",
// as `head` prints several files (NAME: [A-Za-z0-9._-], up to 100 bytes; other parts and any
// text before the first are ignored). The files are written to one temporary directory per
// process, emptied before every input and removed at exit (left behind when an input crashes
// the process); then open() and read() to the end.
#include <fcntl.h>
#include <stdlib.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "drivers/depth/fakenect_recording.h"
#include "tests/fuzz/fuzz_target.h"
#include "tests/support/temp_dir.h"

namespace fm::fuzz_fakenect {
namespace {

namespace fs = std::filesystem;

using fm::test::TempDir;  // tests/support/temp_dir.h

const fs::path& scratch_dir() {
  static const TempDir dir("fm-fuzz-fakenect");
  return dir.path();
}

bool valid_name(std::string_view name) {
  if (name.empty() || name.size() > 100 || name == "." || name == "..") return false;
  for (const char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' ||
                    c == '-';
    if (!ok) return false;
  }
  return true;
}

void write_file(const fs::path& path, std::string_view bytes) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  FM_FUZZ_CHECK(fd >= 0);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    FM_FUZZ_CHECK(n > 0);
    done += static_cast<std::size_t>(n);
  }
  ::close(fd);
}

// Writes the parts of `input` into `dir` (emptied first).
void unpack(std::string_view input, const fs::path& dir) {
  for (const auto& e : fs::directory_iterator(dir)) fs::remove_all(e.path());
  constexpr std::string_view kOpen = "==> ", kClose = " <==";
  std::size_t pos = input.rfind(kOpen, 0) == 0 ? 0 : input.find("\n==> ");
  if (pos != 0 && pos != std::string_view::npos) ++pos;
  while (pos != std::string_view::npos && pos < input.size()) {
    const std::size_t eol = input.find('\n', pos);
    if (eol == std::string_view::npos) return;
    std::string_view name = input.substr(pos + kOpen.size(), eol - pos - kOpen.size());
    const std::size_t start = eol + 1;
    const std::size_t next = input.find("\n==> ", start);
    const std::string_view content = input.substr(start, next == std::string_view::npos ? std::string_view::npos : next - start);
    pos = next == std::string_view::npos ? next : next + 1;
    if (name.size() < kClose.size() || name.substr(name.size() - kClose.size()) != kClose) continue;
    name.remove_suffix(kClose.size());
    if (valid_name(name)) write_file(dir / std::string(name), content);
  }
}

}  // namespace
}  // namespace fm::fuzz_fakenect

FM_FUZZ_TARGET(fakenect) {
  using namespace fm;
  const std::filesystem::path& dir = fuzz_fakenect::scratch_dir();
  fuzz_fakenect::unpack(fuzz::as_text(data, size), dir);
  auto src = ReplaySource::open(dir);
  if (!src) {
    FM_FUZZ_CHECK(fuzz::one_line(src.error().message));
    return 0;
  }
  ReplaySource& r = **src;
  const Intrinsics& K = r.info().intrinsics;
  FM_FUZZ_CHECK(r.num_frames() >= 1 && r.num_frames() <= 100000);
  if (r.info().gravity_cam) {  // a unit vector (depth_source.h)
    FM_FUZZ_CHECK(r.info().gravity_cam->allFinite() && std::abs(r.info().gravity_cam->norm() - 1.0) < 1e-9);
  }
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(K.width) * static_cast<std::size_t>(K.height));
  std::size_t frames = 0;
  for (;;) {
    auto frame = r.read(raw);
    FM_FUZZ_CHECK(frame.ok());
    if (!*frame) break;
    FM_FUZZ_CHECK(++frames <= r.num_frames());
    FM_FUZZ_CHECK((*frame)->time_s >= 0.0);
    if (r.info().encoding == DepthEncoding::kKinectDisparity11) {
      for (const std::uint16_t v : raw) FM_FUZZ_CHECK(v <= kKinectNoData);
    }
  }
  FM_FUZZ_CHECK(frames + static_cast<std::size_t>(r.report().skipped_unreadable) == r.num_frames());
  return 0;
}
