#include "daemon/sensor.h"

#include <algorithm>
#include <system_error>

#include "drivers/depth/freenect_source.h"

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
  if (spec == "freenect" || spec.starts_with("freenect:")) {
    m.live_ = true;
    m.serial_ = spec.size() > 9 ? spec.substr(9) : std::string();
    m.info_.model = "kinect1";
    m.info_.source = m.serial_.empty() ? "libfreenect" : "libfreenect serial " + m.serial_;
    if (m.replay_.intrinsics) {
      m.info_.intrinsics = *m.replay_.intrinsics;
      m.info_.intrinsics_source = "given";
    }
    (void)m.try_open();  // absent now: the service retries
    return m;
  }
  if (!spec.starts_with("replay:")) {
    return make_error(ErrorCode::kUnsupported, "sensor '" + spec +
                                                   "': OpenNI2 (openni2, oni:FILE) and auto are not in this build yet "
                                                   "(issue 17); use replay:DIR or freenect");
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

Status SensorManager::try_open() {
  if (!live_ || current_) return {};
  FreenectConfig fc;
  fc.serial = serial_;
  auto src = make_freenect_source(fc);
  if (!src) {
    last_error_ = src.error().message;
    return std::move(src).error();
  }
  if (!same_format((*src)->info(), info_) && !replay_.intrinsics) {
    // The Kinect's format is fixed (640x480 disparity, the default intrinsics): cannot differ.
    last_error_ = "the sensor's frame format differs from the one the scan buffers were sized for";
    return make_error(ErrorCode::kUnsupported, last_error_);
  }
  current_ = std::move(*src);
  last_error_.clear();
  return {};
}

void SensorManager::lost(const std::string& why) {
  if (!live_) return;
  current_.reset();
  last_error_ = why;
}

Result<DepthSource*> SensorManager::begin_scan() {
  if (live_) {
    if (!current_) return make_error(ErrorCode::kNotFound, "no sensor: " + (last_error_.empty() ? std::string("not found") : last_error_));
    return current_.get();
  }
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
