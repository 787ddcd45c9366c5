#include "daemon/sensor.h"

#include <algorithm>
#include <cstdio>
#include <system_error>

#include "drivers/depth/freenect_source.h"
#include "drivers/depth/openni2_source.h"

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
  const bool freenect = spec == "freenect" || spec.starts_with("freenect:");
  const bool openni2 = spec == "openni2" || spec.starts_with("openni2:");
  if (freenect || openni2) {
    m.live_ = true;
    m.kind_ = freenect ? Kind::kFreenect : Kind::kOpenNi2;
    const std::size_t prefix = freenect ? 9 : 8;
    m.serial_ = spec.size() > prefix ? spec.substr(prefix) : std::string();
    if (freenect) {
      m.info_.model = "kinect1";
      m.info_.source = m.serial_.empty() ? "libfreenect" : "libfreenect serial " + m.serial_;
    } else {
      // Until the device is seen: what an Xtion / PrimeSense gives (640x480 millimetres).
      m.info_.model = "OpenNI2 device";
      m.info_.source = m.serial_.empty() ? "OpenNI2 first device" : "OpenNI2 " + m.serial_;
      m.info_.encoding = DepthEncoding::kMillimetres;
      m.info_.intrinsics = openni2_default_intrinsics(640, 480);
    }
    if (m.replay_.intrinsics) {
      m.info_.intrinsics = *m.replay_.intrinsics;
      m.info_.intrinsics_source = "given";
    }
    if (m.kind_ == Kind::kOpenNi2) {
      // Present at start: the scan buffers take its format (its size and field of view).
      // Absent: the format above stands, and a device that differs is refused when it comes.
      auto src = m.open_live();
      if (!src) {
        m.last_error_ = src.error().message;
        return m;
      }
      const Intrinsics given = m.info_.intrinsics;
      const std::string given_source = m.info_.intrinsics_source;
      m.info_ = (*src)->info();
      if (m.replay_.intrinsics) {
        m.info_.intrinsics = given;
        m.info_.intrinsics_source = given_source;
      }
      if (!m.fits((*src)->info())) {
        m.last_error_ = "the sensor's frame size differs from the given intrinsics'";
        return m;
      }
      m.current_ = std::move(*src);
      return m;
    }
    (void)m.try_open();  // absent now: the service retries
    return m;
  }
  if (spec.starts_with("oni:")) {
    m.kind_ = Kind::kOni;
    const fs::path file = spec.substr(4);
    if (file.empty()) return make_error(ErrorCode::kInvalidArgument, "sensor 'oni:': no .oni file named");
    m.recordings_.push_back(file);
    OpenNi2Config oc;
    oc.oni_file = file;
    auto first = make_openni2_source(oc);
    if (!first) return make_error(first.error().code, "sensor '" + spec + "': " + first.error().message);
    m.info_ = (*first)->info();
    if (m.replay_.intrinsics) {
      m.info_.intrinsics = *m.replay_.intrinsics;
      m.info_.intrinsics_source = "given";
    }
    return m;
  }
  if (!spec.starts_with("replay:")) {
    return make_error(ErrorCode::kUnsupported,
                      "sensor '" + spec + "': use replay:DIR, oni:FILE, freenect[:SERIAL] or openni2[:URI] (auto is not in this build yet, issue 17)");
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

bool SensorManager::fits(const SensorInfo& got) const {
  if (!replay_.intrinsics) return same_format(got, info_);
  // Calibrated intrinsics replace the sensor's own: only the size and encoding must agree.
  return got.encoding == info_.encoding && got.intrinsics.width == info_.intrinsics.width &&
         got.intrinsics.height == info_.intrinsics.height;
}

const char* SensorManager::library() const noexcept {
  switch (kind_) {
    case Kind::kReplay: return "recording";
    case Kind::kOni: return "OpenNI2 OniFile";
    case Kind::kFreenect: return "libfreenect";
    case Kind::kOpenNi2: return "OpenNI2";
  }
  return "?";
}

Result<std::unique_ptr<DepthSource>> SensorManager::open_recording(const fs::path& path) const {
  if (kind_ == Kind::kOni) {
    OpenNi2Config oc;
    oc.oni_file = path;
    return make_openni2_source(oc);
  }
  auto src = ReplaySource::open(path, replay_);
  if (!src) return std::move(src).error();
  return std::unique_ptr<DepthSource>(std::move(*src));
}

Result<std::unique_ptr<DepthSource>> SensorManager::open_live() const {
  if (kind_ == Kind::kOpenNi2) {
    OpenNi2Config oc;
    oc.uri = serial_;
    return make_openni2_source(oc);
  }
  FreenectConfig fc;
  fc.serial = serial_;
  return make_freenect_source(fc);
}

Status SensorManager::try_open() {
  if (!live_ || current_) return {};
  auto src = open_live();
  if (!src) {
    last_error_ = src.error().message;
    return std::move(src).error();
  }
  const SensorInfo& got = (*src)->info();
  if (!fits(got)) {
    // The Kinect's format is fixed (640x480 disparity, the default intrinsics); an OpenNI2
    // device absent at start was assumed 640x480 millimetres with the nominal field of view.
    char what[200];
    std::snprintf(what, sizeof what, "%dx%d %s fx %.1f", got.intrinsics.width, got.intrinsics.height,
                  depth_encoding_name(got.encoding), got.intrinsics.fx);
    last_error_ = std::string("the sensor's frame format (") + what +
                  ") differs from the one the scan buffers were sized for; restart facemorphd with it plugged in, or set intrinsics";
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
  auto src = open_recording(dir);
  if (!src) return std::move(src).error();
  if (!fits((*src)->info())) {
    return make_error(ErrorCode::kInvalidArgument, "recording " + dir.string() +
                                                       ": its frame size, encoding or intrinsics differ from the first "
                                                       "recording's, for which the scan buffers were sized");
  }
  current_ = std::move(*src);
  return current_.get();
}

}  // namespace fm::daemon
