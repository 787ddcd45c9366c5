#include "drivers/depth/fakenect_recording.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "storage/files/atomic_write.h"

namespace fm {
namespace {

constexpr std::uintmax_t kMaxIndexBytes = 16u << 20;
constexpr std::uintmax_t kMaxSidecarBytes = 1u << 20;
constexpr std::size_t kMaxFrames = 100000;  // about an hour at 30 Hz

Error rec_error(ErrorCode code, const std::string& what) { return make_error(code, "recording: " + what); }

// The sidecar's "depth_format".
const char* depth_format_name(DepthEncoding e) { return e == DepthEncoding::kMillimetres ? "mm" : "raw11"; }

std::string header_for(int width, int height) {
  return "P5 " + std::to_string(width) + " " + std::to_string(height) + " 65535\n";
}

// File name as fakenect-record writes it: "%c-%f-%u.%s" (d .pgm, r .ppm, a .dump).
std::string frame_name(char type, double time_s, std::uint32_t timestamp, const char* ext) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%c-%f-%" PRIu32 ".%s", type, time_s, timestamp, ext);
  return buf;
}

// Parses "<type>-<seconds>-<timestamp>..." as fakenect does (sscanf "%c-%lf-%u").
bool parse_frame_name(const std::string& name, char& type, double& time_s, std::uint32_t& timestamp) {
  unsigned int ts = 0;
  if (std::sscanf(name.c_str(), "%c-%lf-%u", &type, &time_s, &ts) != 3) return false;
  // "d-nan-1.pgm" has no order and no time; beyond 1e12 s (31 000 years) the differences of two
  // times may not be finite.
  if (!(std::fabs(time_s) <= 1e12)) return false;
  timestamp = ts;
  return true;
}

Result<Intrinsics> parse_intrinsics(const nlohmann::json& j) {
  Intrinsics K;
  if (!j.is_object()) return rec_error(ErrorCode::kParse, "'intrinsics' must be an object");
  const char* keys[] = {"fx", "fy", "cx", "cy"};
  double* dst[] = {&K.fx, &K.fy, &K.cx, &K.cy};
  for (int i = 0; i < 4; ++i) {
    if (!j.contains(keys[i]) || !j[keys[i]].is_number()) {
      return rec_error(ErrorCode::kParse, std::string("intrinsics: '") + keys[i] + "' must be a number");
    }
    *dst[i] = j[keys[i]].get<double>();
  }
  int* sides[] = {&K.width, &K.height};
  for (int i = 0; i < 2; ++i) {
    const char* k = i == 0 ? "width" : "height";
    if (!j.contains(k) || !j[k].is_number_integer()) {
      return rec_error(ErrorCode::kParse, std::string("intrinsics: '") + k + "' must be an integer");
    }
    // Range-checked as the JSON number: get<int>() would wrap 4294967936 to 640.
    const nlohmann::json& v = j[k];
    const bool fits = v.is_number_unsigned() ? v.get<std::uint64_t>() <= 4096
                                             : v.get<std::int64_t>() >= 0 && v.get<std::int64_t>() <= 4096;
    *sides[i] = fits ? static_cast<int>(v.get<std::int64_t>()) : -1;
  }
  if (K.width <= 0 || K.height <= 0 || K.width > 4096 || K.height > 4096 || !(K.fx > 0) || !(K.fy > 0) ||
      !std::isfinite(K.fx + K.fy + K.cx + K.cy)) {
    return rec_error(ErrorCode::kParse, "intrinsics are out of range");
  }
  if (K.width % 4 != 0 || K.height % 4 != 0) {
    return rec_error(ErrorCode::kUnsupported, "intrinsics: the image size must be a multiple of 4 (the depth pyramid's levels)");
  }
  return K;
}

// The sidecar, if the recording has one (fakenect-record writes none): sensor model and
// intrinsics. Absent: the Kinect v1 defaults (DESIGN.md), has_sidecar false.
Result<SensorInfo> read_sidecar(const std::filesystem::path& dir, std::string& text_out, bool& has_sidecar) {
  SensorInfo info;
  info.source = dir.string();
  info.model = "kinect1";
  info.intrinsics_source = "defaults";
  std::error_code ec;
  has_sidecar = std::filesystem::exists(dir / kSidecarName, ec);
  if (!has_sidecar) return info;
  auto text = read_file_limited(dir / kSidecarName, kMaxSidecarBytes);
  if (!text) return rec_error(ErrorCode::kIo, (dir / kSidecarName).string() + " is unreadable: " + text.error().message);
  text_out = *text;
  if (auto s = parse_sidecar_json(*text, info); !s) return std::move(s).error();
  return info;
}

// One freenect_raw_tilt_state as fakenect-record dumps it (native little-endian): int16
// accelerometer x, y, z, then the tilt angle and status. Only the first 6 bytes are used.
bool read_accel_dump(const std::string& path, Vec3& counts) {
  auto bytes = read_file_limited(path, 64);
  if (!bytes || bytes->size() < 6) return false;
  const auto* b = reinterpret_cast<const unsigned char*>(bytes->data());
  const auto i16 = [&](int k) { return static_cast<std::int16_t>(static_cast<std::uint16_t>(b[2 * k] | (b[2 * k + 1] << 8))); };
  counts = Vec3(i16(0), i16(1), i16(2));
  return true;
}

}  // namespace

Status parse_sidecar_json(std::string_view text, SensorInfo& info) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return rec_error(ErrorCode::kParse, "sidecar is not a JSON object");
  if (!j.contains("sensor") || !j["sensor"].is_string()) return rec_error(ErrorCode::kParse, "sidecar has no 'sensor'");
  info.model = j["sensor"].get<std::string>();
  if (!j.contains("intrinsics")) return rec_error(ErrorCode::kParse, "sidecar has no 'intrinsics'");
  auto K = parse_intrinsics(j["intrinsics"]);
  if (!K) return std::move(K).error();
  info.intrinsics = *K;
  info.intrinsics_source = "sidecar";
  if (j.contains("depth_format")) {
    const nlohmann::json& f = j["depth_format"];
    const std::string name = f.is_string() ? f.get<std::string>() : f.dump();
    if (name == "mm") {
      info.encoding = DepthEncoding::kMillimetres;
    } else if (name != "raw11") {
      std::string shown = name.substr(0, 40);  // a "\n" escaped in the JSON string must not end the message's line
      for (char& c : shown) {
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
      }
      return rec_error(ErrorCode::kUnsupported, "sidecar: depth_format " + shown + " (known: raw11, mm)");
    }
  }
  return {};
}

Result<Intrinsics> parse_intrinsics_json(std::string_view text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return make_error(ErrorCode::kParse, "not a JSON object");
  return parse_intrinsics(j.contains("intrinsics") ? j["intrinsics"] : j);
}

std::string encode_pgm_frame(std::span<const std::uint16_t> raw, int width, int height) {
  std::string out = header_for(width, height);
  const std::size_t header = out.size();
  out.resize(header + 2 * raw.size());
  for (std::size_t i = 0; i < raw.size(); ++i) {
    out[header + 2 * i] = static_cast<char>(raw[i] & 0xff);
    out[header + 2 * i + 1] = static_cast<char>(raw[i] >> 8);
  }
  return out;
}

FakenectWriter::FakenectWriter(std::filesystem::path dir, RecordingSidecar sidecar)
    : dir_(std::move(dir)), sidecar_(std::move(sidecar)) {}

Result<FakenectWriter> FakenectWriter::create(const std::filesystem::path& dir, const RecordingSidecar& sidecar) {
  if (!sidecar.write && sidecar.encoding != DepthEncoding::kKinectDisparity11) {
    return rec_error(ErrorCode::kInvalidArgument, "a millimetre recording needs its sidecar (fakenect-record's format is 11-bit disparity only)");
  }
  std::error_code ec;
  if (std::filesystem::exists(dir / "INDEX.txt", ec)) {
    return rec_error(ErrorCode::kInvalidArgument, dir.string() + " already holds a recording (INDEX.txt)");
  }
  std::filesystem::create_directories(dir, ec);
  if (ec) return rec_error(ErrorCode::kIo, "cannot create " + dir.string() + ": " + ec.message());
  return FakenectWriter(dir, sidecar);
}

Status FakenectWriter::write_depth(std::span<const std::uint16_t> raw, double time_s, std::uint32_t timestamp) {
  const Intrinsics& K = sidecar_.intrinsics;
  if (raw.size() != static_cast<std::size_t>(K.width) * static_cast<std::size_t>(K.height)) {
    return rec_error(ErrorCode::kInvalidArgument, "frame size does not match the intrinsics");
  }
  if (sidecar_.encoding == DepthEncoding::kKinectDisparity11 &&
      std::any_of(raw.begin(), raw.end(), [](std::uint16_t v) { return v > kKinectNoData; })) {
    return rec_error(ErrorCode::kInvalidArgument, "a disparity frame holds values beyond 11 bits");
  }
  buffer_ = encode_pgm_frame(raw, K.width, K.height);
  const std::string name = frame_name('d', time_s, timestamp, "pgm");
  if (auto s = write_file_atomic(dir_ / name, buffer_); !s) return s;
  index_.push_back(name);
  return {};
}

std::array<std::int16_t, 3> kinect_accel_counts(const Vec3& gravity_cam) {
  const Vec3 g = gravity_cam.normalized() * kKinectAccelCountsPerG;
  const auto c = [](double v) { return static_cast<std::int16_t>(std::lround(v)); };
  return {c(g.x()), c(g.y()), c(-g.z())};
}

Status FakenectWriter::write_accel(const std::array<std::int16_t, 3>& counts, double time_s, std::uint32_t timestamp) {
  std::string state(12, '\0');
  for (int k = 0; k < 3; ++k) {
    const auto v = static_cast<std::uint16_t>(counts[static_cast<std::size_t>(k)]);
    state[static_cast<std::size_t>(2 * k)] = static_cast<char>(v & 0xff);
    state[static_cast<std::size_t>(2 * k + 1)] = static_cast<char>(v >> 8);
  }
  const std::string name = frame_name('a', time_s, timestamp, "dump");
  if (auto s = write_file_atomic(dir_ / name, state); !s) return s;
  index_.push_back(name);
  return {};
}

Status FakenectWriter::write_rgb(std::span<const std::uint8_t> rgb, double time_s, std::uint32_t timestamp) {
  const Intrinsics& K = sidecar_.intrinsics;
  if (rgb.size() != 3u * static_cast<std::size_t>(K.width) * static_cast<std::size_t>(K.height)) {
    return rec_error(ErrorCode::kInvalidArgument, "RGB frame size does not match the intrinsics");
  }
  buffer_ = "P6 " + std::to_string(K.width) + " " + std::to_string(K.height) + " 255\n";
  buffer_.append(reinterpret_cast<const char*>(rgb.data()), rgb.size());
  const std::string name = frame_name('r', time_s, timestamp, "ppm");
  if (auto s = write_file_atomic(dir_ / name, buffer_); !s) return s;
  index_.push_back(name);
  return {};
}

Status FakenectWriter::finish() {
  nlohmann::ordered_json j = nlohmann::ordered_json::parse(sidecar_.sidecar_json_extra, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return rec_error(ErrorCode::kInvalidArgument, "sidecar extra is not a JSON object");
  const Intrinsics& K = sidecar_.intrinsics;
  j["sensor"] = sidecar_.sensor;
  j["intrinsics"] = intrinsics_to_json(K);
  j["depth_format"] = depth_format_name(sidecar_.encoding);
  j["frames"] = std::count_if(index_.begin(), index_.end(), [](const std::string& n) { return n[0] == 'd'; });
  if (sidecar_.write) {
    if (auto s = write_file_atomic(dir_ / kSidecarName, j.dump(2) + "\n"); !s) return s;
  }
  std::string index;
  for (const std::string& name : index_) index += name + "\n";
  return write_file_atomic(dir_ / "INDEX.txt", index);
}

nlohmann::ordered_json intrinsics_to_json(const Intrinsics& K) {
  return {{"fx", K.fx}, {"fy", K.fy}, {"cx", K.cx}, {"cy", K.cy}, {"width", K.width}, {"height", K.height}};
}

Result<Intrinsics> read_intrinsics_file(const std::filesystem::path& path) {
  auto text = read_file_limited(path, kMaxSidecarBytes);
  if (!text) return std::move(text).error();
  auto K = parse_intrinsics_json(*text);
  if (!K) return make_error(K.error().code, path.string() + ": " + K.error().message);
  return K;
}

Result<std::unique_ptr<ReplaySource>> ReplaySource::open(const std::filesystem::path& dir, const ReplayOptions& options) {
  std::unique_ptr<ReplaySource> src(new ReplaySource());
  ReplayReport& rep = src->report_;
  auto info = read_sidecar(dir, src->sidecar_text_, rep.has_sidecar);
  if (!info) return std::move(info).error();
  src->info_ = *info;
  if (options.intrinsics) {
    src->info_.intrinsics = *options.intrinsics;
    src->info_.intrinsics_source = "given";
  }
  rep.intrinsics_source = src->info_.intrinsics_source;
  auto index = read_file_limited(dir / "INDEX.txt", kMaxIndexBytes);
  if (!index) return rec_error(ErrorCode::kNotFound, (dir / "INDEX.txt").string() + " is missing or unreadable");
  const Intrinsics& K = src->info_.intrinsics;
  const std::uintmax_t expected = header_for(K.width, K.height).size() + 2ull * static_cast<std::uintmax_t>(K.width) *
                                                                            static_cast<std::uintmax_t>(K.height);
  std::istringstream lines(*index);
  std::string line;
  int line_no = 0;
  Vec3 accel_sum = Vec3::Zero();
  while (std::getline(lines, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    char type = 0;
    FrameFile f{};
    if (!parse_frame_name(line, type, f.time_s, f.timestamp)) {
      return rec_error(ErrorCode::kParse, "INDEX.txt line " + std::to_string(line_no) + ": '" + line.substr(0, 120) +
                                              "' is not <type>-<seconds>-<timestamp>...");
    }
    if (line.find('/') != std::string::npos) {
      return rec_error(ErrorCode::kParse, "INDEX.txt line " + std::to_string(line_no) + " names a path outside the recording");
    }
    if (type == 'r') {
      ++rep.rgb_listed;
      continue;
    }
    if (type == 'a') {
      ++rep.accel_listed;
      Vec3 counts;
      if (read_accel_dump((dir / line).string(), counts) && counts.norm() > 0.25 * kKinectAccelCountsPerG) {
        accel_sum += counts;
        ++rep.accel_samples;
      } else {
        ++rep.accel_unreadable;
      }
      continue;
    }
    if (type != 'd') {
      ++rep.other_listed;
      continue;
    }
    f.listed = rep.depth_listed++;
    f.path = (dir / line).string();
    std::error_code ec;
    const std::uintmax_t size = std::filesystem::file_size(f.path, ec);
    if (ec) {
      ++rep.skipped_missing;
      continue;
    }
    if (size != expected) {
      ++rep.skipped_truncated;
      continue;
    }
    if (!src->frames_.empty()) {
      const FrameFile& last = src->frames_.back();
      if (f.timestamp == last.timestamp) {
        ++rep.skipped_duplicate;
        continue;
      }
      if (!(f.time_s > last.time_s)) {
        ++rep.skipped_out_of_order;
        continue;
      }
    }
    if (src->frames_.size() >= kMaxFrames) return rec_error(ErrorCode::kOutOfRange, "more than 100000 depth frames");
    src->frames_.push_back(std::move(f));
  }
  if (src->frames_.empty()) {
    return rec_error(ErrorCode::kNotFound, (dir / "INDEX.txt").string() + " leaves no usable depth frame (" +
                                               std::to_string(rep.depth_listed) + " listed: " + std::to_string(rep.skipped_missing) +
                                               " missing, " + std::to_string(rep.skipped_truncated) + " of the wrong size)");
  }
  // Gaps (frames the sensor dropped): against the median period of the kept frames.
  if (src->frames_.size() >= 3) {
    constexpr int kMaxLost = std::numeric_limits<int>::max();
    std::vector<double> dt;
    for (std::size_t i = 1; i < src->frames_.size(); ++i) dt.push_back(src->frames_[i].time_s - src->frames_[i - 1].time_s);
    std::vector<double> sorted = dt;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    const double period = sorted[sorted.size() / 2];
    for (const double d : dt) {
      if (period > 0 && d > 1.5 * period) {
        ++rep.gaps;
        // Saturating: an index may put a gap of 1e300 periods between two frames.
        const double lost = static_cast<double>(rep.frames_lost_in_gaps) + std::round(d / period) - 1.0;
        rep.frames_lost_in_gaps = lost < kMaxLost ? static_cast<int>(lost) : kMaxLost;
      }
    }
  }
  // The sensor's tilt: gravity from the mean accelerometer reading. The counts are the specific
  // force (the reaction to gravity: a level sensor reads about +819 on its y axis) in the
  // accelerometer's frame, which shares the depth camera's z axis (forward) and has y up and x
  // to the left (the Kinect SDK's accelerometer frame); the camera has x right, y down.
  // A mean too short to give a direction (readings that cancel, a sensor being moved) gives
  // none: a zero vector would pass for a unit one.
  if (rep.accel_samples > 0) {
    const Vec3 f = accel_sum / rep.accel_samples;
    if (f.norm() > 0.25 * kKinectAccelCountsPerG) src->info_.gravity_cam = Vec3(f.x(), f.y(), -f.z()).normalized();
  }
  const double t0 = src->frames_.front().time_s;
  for (FrameFile& f : src->frames_) f.time_s -= t0;
  src->buffer_.resize(static_cast<std::size_t>(expected));
  return src;
}

bool ReplaySource::decode(const FrameFile& f, std::span<std::uint16_t> raw) {
  const Intrinsics& K = info_.intrinsics;
  const std::size_t n = static_cast<std::size_t>(K.width) * static_cast<std::size_t>(K.height);
  const int fd = ::open(f.path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  std::size_t got = 0;
  while (got < buffer_.size()) {
    const ssize_t r = ::read(fd, buffer_.data() + got, buffer_.size() - got);
    if (r <= 0) break;
    got += static_cast<std::size_t>(r);
  }
  ::close(fd);
  if (got != buffer_.size()) return false;
  const std::string header = header_for(K.width, K.height);
  if (std::memcmp(buffer_.data(), header.data(), header.size()) != 0) return false;
  const auto* bytes = reinterpret_cast<const unsigned char*>(buffer_.data() + header.size());
  // Millimetres use all 16 bits; a disparity beyond 11 bits is a damaged file.
  const std::uint16_t max_value = info_.encoding == DepthEncoding::kMillimetres ? 0xffff : kKinectNoData;
  for (std::size_t i = 0; i < n; ++i) {
    const auto v = static_cast<std::uint16_t>(bytes[2 * i] | (bytes[2 * i + 1] << 8));
    if (v > max_value) return false;
    raw[i] = v;
  }
  return true;
}

Result<std::optional<FrameMeta>> ReplaySource::read(std::span<std::uint16_t> raw) {
  const Intrinsics& K = info_.intrinsics;
  if (raw.size() != static_cast<std::size_t>(K.width) * static_cast<std::size_t>(K.height)) {
    return rec_error(ErrorCode::kInvalidArgument, "read buffer does not match the frame size");
  }
  while (next_ < frames_.size()) {
    const FrameFile& f = frames_[next_++];
    if (!decode(f, raw)) {  // changed or damaged since open(): skipped and counted
      ++report_.skipped_unreadable;
      continue;
    }
    FrameMeta meta;
    meta.index = emitted_++;
    meta.source_index = f.listed;
    meta.time_s = f.time_s;
    meta.timestamp = f.timestamp;
    return std::optional<FrameMeta>{meta};
  }
  return std::optional<FrameMeta>{};
}

}  // namespace fm
