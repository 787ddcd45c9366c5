#include "daemon/sensor.h"

#include <algorithm>
#include <system_error>

#include "drivers/depth/fakenect_recording.h"

namespace fm::daemon {
namespace {

namespace fs = std::filesystem;

bool same_format(const SensorInfo& a, const SensorInfo& b) {
  const Intrinsics& x = a.intrinsics;
  const Intrinsics& y = b.intrinsics;
  return a.encoding == b.encoding && x.width == y.width && x.height == y.height && x.fx == y.fx && x.fy == y.fy &&
         x.cx == y.cx && x.cy == y.cy;
}

}  // namespace

Result<SensorManager> SensorManager::open(const std::string& spec, const std::string& intrinsics_file) {
  SensorManager m;
  m.spec_ = spec;
  if (!intrinsics_file.empty()) {
    auto K = read_intrinsics_file(intrinsics_file);
    if (!K) return std::move(K).error();
    m.replay_.intrinsics = *K;
  }
  if (!spec.starts_with("replay:")) {
    return make_error(ErrorCode::kUnsupported, "sensor '" + spec +
                                                   "': the live drivers (freenect, openni2, auto) are not in this build yet "
                                                   "(issue 17); use sensor = replay:DIR");
  }
  const fs::path dir = spec.substr(7);
  std::error_code ec;
  if (fs::is_regular_file(dir / "INDEX.txt", ec)) {
    m.recordings_.push_back(dir);
  } else if (fs::is_directory(dir, ec)) {
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      if (e.is_directory(ec) && fs::is_regular_file(e.path() / "INDEX.txt", ec)) m.recordings_.push_back(e.path());
    }
    std::sort(m.recordings_.begin(), m.recordings_.end());
  }
  if (m.recordings_.empty()) {
    return make_error(ErrorCode::kNotFound, "sensor '" + spec + "': no recording there (neither INDEX.txt nor */INDEX.txt)");
  }
  auto first = ReplaySource::open(m.recordings_.front(), m.replay_);
  if (!first) return std::move(first).error();
  m.info_ = (*first)->info();
  return m;
}

Result<DepthSource*> SensorManager::begin_scan() {
  current_.reset();
  const fs::path& dir = recordings_[next_];
  next_ = (next_ + 1) % recordings_.size();
  auto src = ReplaySource::open(dir, replay_);
  if (!src) return std::move(src).error();
  if (!same_format((*src)->info(), info_)) {
    return make_error(ErrorCode::kInvalidArgument, "recording " + dir.string() +
                                                       ": its frame size, encoding or intrinsics differ from the first "
                                                       "recording's, for which the scan buffers were sized");
  }
  current_ = std::move(*src);
  return current_.get();
}

}  // namespace fm::daemon
