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

std::string describe(const SeenDevice& d) {
  std::string s = std::string(library_name(d.library)) + " " + (d.model.empty() ? "device" : d.model);
  if (!d.id.empty()) {
    s += (d.library == SeenDevice::Library::kFreenect ? " serial " : " ") + d.id;
  } else if (d.library == SeenDevice::Library::kFreenect) {
    s += " (device " + std::to_string(d.index) + ")";
  }
  return s;
}

}  // namespace

const char* library_name(SeenDevice::Library l) noexcept {
  return l == SeenDevice::Library::kFreenect ? "libfreenect" : "OpenNI2";
}

std::vector<SeenDevice> auto_candidates(std::span<const SeenDevice> seen, std::string_view preferred) {
  std::vector<SeenDevice> out;
  const auto is_preferred = [&](const SeenDevice& d) { return !preferred.empty() && d.id == preferred; };
  for (const SeenDevice& d : seen) {
    if (is_preferred(d)) out.push_back(d);
  }
  if (!preferred.empty() && out.empty()) {
    SeenDevice u;
    u.library = SeenDevice::Library::kOpenNi2;
    u.id = std::string(preferred);
    u.listed = false;
    out.push_back(u);
  }
  for (const auto lib : {SeenDevice::Library::kFreenect, SeenDevice::Library::kOpenNi2}) {
    for (const SeenDevice& d : seen) {
      if (d.library == lib && !is_preferred(d)) out.push_back(d);
    }
  }
  return out;
}

Result<SensorManager> SensorManager::open(const std::string& spec, const std::string& intrinsics_file) {
  SensorManager m;
  m.spec_ = spec;
  if (!intrinsics_file.empty()) {
    auto K = read_intrinsics_file(intrinsics_file);
    if (!K) return std::move(K).error();
    m.replay_.intrinsics = *K;
  }
  if (spec == "auto" || spec.starts_with("auto:")) {
    m.live_ = true;
    m.auto_ = true;
    m.kind_ = Kind::kFreenect;
    m.preferred_ = spec.size() > 5 ? spec.substr(5) : std::string();
    // Until a device is taken: the Kinect v1's format (see the header).
    m.info_.model = "kinect1";
    m.info_.source = spec;
    if (m.replay_.intrinsics) {
      m.info_.intrinsics = *m.replay_.intrinsics;
      m.info_.intrinsics_source = "given";
    }
    (void)m.open_auto(true);  // none now: the service retries
    return m;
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
                      "sensor '" + spec + "': use replay:DIR, oni:FILE, freenect[:SERIAL], openni2[:URI] or auto[:SERIAL]");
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

std::vector<SeenDevice> SensorManager::enumerate() {
  std::vector<SeenDevice> all;
  for (const FreenectDeviceInfo& k : list_freenect_devices()) {
    SeenDevice d;
    d.library = SeenDevice::Library::kFreenect;
    d.model = "Kinect v1";
    d.id = k.camera_serial;
    d.index = k.index;
    all.push_back(std::move(d));
  }
  if (auto list = list_openni2_devices(); list) {  // OpenNI2 that cannot initialise lists nothing
    for (const OpenNi2DeviceInfo& o : *list) {
      SeenDevice d;
      d.library = SeenDevice::Library::kOpenNi2;
      d.model = o.vendor + (o.vendor.empty() || o.name.empty() ? "" : " ") + o.name;
      d.id = o.uri;
      d.usb_vendor_id = o.usb_vendor_id;
      d.usb_product_id = o.usb_product_id;
      all.push_back(std::move(d));
    }
  }
  seen_total_ = all.size();
  seen_.assign(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(std::min(all.size(), kAutoSeenMax)));
  return all;
}

Status SensorManager::open_auto(bool at_start) {
  const std::vector<SeenDevice> all = enumerate();
  std::string failed, refused;
  char format[120];
  for (const SeenDevice& d : auto_candidates(all, preferred_)) {
    const bool openni2 = d.library == SeenDevice::Library::kOpenNi2;
    const DepthEncoding enc = openni2 ? DepthEncoding::kMillimetres : DepthEncoding::kKinectDisparity11;
    std::snprintf(format, sizeof format, "%dx%d %s", info_.intrinsics.width, info_.intrinsics.height,
                  depth_encoding_name(info_.encoding));
    const std::string restart =
        std::string(", but the scans were set up at start for ") + format + " frames: restart facemorphd with it plugged in";
    if (!at_start && enc != info_.encoding) {
      if (d.listed && refused.empty()) refused = "auto: found " + describe(d) + restart;
      continue;
    }
    Result<std::unique_ptr<DepthSource>> src = make_error(ErrorCode::kNotFound, "");
    if (openni2) {
      OpenNi2Config oc;
      oc.uri = d.id;
      src = make_openni2_source(oc);
    } else {
      FreenectConfig fc;
      fc.serial = d.id;
      fc.index = d.index;
      src = make_freenect_source(fc);
    }
    if (!src) {
      if (d.listed && failed.empty()) failed = "auto: " + describe(d) + ": " + src.error().message;
      continue;
    }
    const SensorInfo before = info_;
    if (at_start && openni2) {  // its format for the scan buffers, as openni2[:URI] at start
      info_ = (*src)->info();
      if (replay_.intrinsics) {
        info_.intrinsics = before.intrinsics;
        info_.intrinsics_source = before.intrinsics_source;
      }
    }
    if (!fits((*src)->info())) {
      const Intrinsics& k = (*src)->info().intrinsics;
      info_ = before;
      if (refused.empty()) {
        refused = "auto: found " + describe(d) + " (" + std::to_string(k.width) + "x" + std::to_string(k.height) + ")" +
                  (at_start ? ", but its frame size differs from the given intrinsics'" : restart + ", or set intrinsics");
      }
      continue;
    }
    kind_ = openni2 ? Kind::kOpenNi2 : Kind::kFreenect;
    serial_ = d.id;
    chosen_ = d;
    if (chosen_->model.empty()) chosen_->model = (*src)->info().model;
    current_ = std::move(*src);
    last_error_.clear();
    return {};
  }
  last_error_ = !refused.empty()  ? refused
                : !failed.empty() ? failed
                                  : "auto: neither libfreenect nor OpenNI2 sees a device";
  return make_error(refused.empty() ? ErrorCode::kNotFound : ErrorCode::kUnsupported, last_error_);
}

Status SensorManager::try_open() {
  if (!live_ || current_) return {};
  if (auto_) return open_auto(false);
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
