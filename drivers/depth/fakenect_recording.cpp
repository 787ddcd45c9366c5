#include "drivers/depth/fakenect_recording.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <sstream>

#include <nlohmann/json.hpp>

#include "storage/files/atomic_write.h"

namespace fm {
namespace {

constexpr std::uintmax_t kMaxIndexBytes = 16u << 20;
constexpr std::uintmax_t kMaxSidecarBytes = 1u << 20;
constexpr std::size_t kMaxFrames = 100000;  // about an hour at 30 Hz

Error rec_error(ErrorCode code, const std::string& what) { return make_error(code, "recording: " + what); }

std::string header_for(int width, int height) {
  return "P5 " + std::to_string(width) + " " + std::to_string(height) + " 65535\n";
}

// File name as fakenect-record writes it: "d-%f-%u.pgm".
std::string frame_name(double time_s, std::uint32_t timestamp) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "d-%f-%" PRIu32 ".pgm", time_s, timestamp);
  return buf;
}

// Parses "<type>-<seconds>-<timestamp>..." as fakenect does (sscanf "%c-%lf-%u").
bool parse_frame_name(const std::string& name, char& type, double& time_s, std::uint32_t& timestamp) {
  unsigned int ts = 0;
  if (std::sscanf(name.c_str(), "%c-%lf-%u", &type, &time_s, &ts) != 3) return false;
  timestamp = ts;
  return true;
}

Result<Intrinsics> parse_intrinsics(const nlohmann::json& j) {
  Intrinsics K;
  if (!j.is_object()) return rec_error(ErrorCode::kParse, "sidecar 'intrinsics' must be an object");
  const char* keys[] = {"fx", "fy", "cx", "cy"};
  double* dst[] = {&K.fx, &K.fy, &K.cx, &K.cy};
  for (int i = 0; i < 4; ++i) {
    if (!j.contains(keys[i]) || !j[keys[i]].is_number()) {
      return rec_error(ErrorCode::kParse, std::string("sidecar intrinsics: '") + keys[i] + "' must be a number");
    }
    *dst[i] = j[keys[i]].get<double>();
  }
  for (const char* k : {"width", "height"}) {
    if (!j.contains(k) || !j[k].is_number_integer()) {
      return rec_error(ErrorCode::kParse, std::string("sidecar intrinsics: '") + k + "' must be an integer");
    }
  }
  K.width = j["width"].get<int>();
  K.height = j["height"].get<int>();
  if (K.width <= 0 || K.height <= 0 || K.width > 4096 || K.height > 4096 || !(K.fx > 0) || !(K.fy > 0)) {
    return rec_error(ErrorCode::kParse, "sidecar intrinsics are out of range");
  }
  return K;
}

Result<SensorInfo> read_sidecar(const std::filesystem::path& dir, std::string& text_out) {
  auto text = read_file_limited(dir / kSidecarName, kMaxSidecarBytes);
  if (!text) {
    return rec_error(ErrorCode::kNotFound, (dir / kSidecarName).string() +
                                               " is missing or unreadable: every recording needs its sidecar "
                                               "(sensor model and intrinsics)");
  }
  text_out = *text;
  nlohmann::json j = nlohmann::json::parse(*text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return rec_error(ErrorCode::kParse, "sidecar is not a JSON object");
  SensorInfo info;
  info.source = dir.string();
  if (!j.contains("sensor") || !j["sensor"].is_string()) return rec_error(ErrorCode::kParse, "sidecar has no 'sensor'");
  info.model = j["sensor"].get<std::string>();
  if (!j.contains("intrinsics")) return rec_error(ErrorCode::kParse, "sidecar has no 'intrinsics'");
  auto K = parse_intrinsics(j["intrinsics"]);
  if (!K) return std::move(K).error();
  info.intrinsics = *K;
  return info;
}

}  // namespace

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
  buffer_ = encode_pgm_frame(raw, K.width, K.height);
  const std::string name = frame_name(time_s, timestamp);
  if (auto s = write_file_atomic(dir_ / name, buffer_); !s) return s;
  index_.push_back(name);
  return {};
}

Status FakenectWriter::finish() {
  nlohmann::ordered_json j = nlohmann::ordered_json::parse(sidecar_.sidecar_json_extra, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return rec_error(ErrorCode::kInvalidArgument, "sidecar extra is not a JSON object");
  const Intrinsics& K = sidecar_.intrinsics;
  j["sensor"] = sidecar_.sensor;
  j["intrinsics"] = {{"fx", K.fx}, {"fy", K.fy}, {"cx", K.cx}, {"cy", K.cy}, {"width", K.width}, {"height", K.height}};
  j["depth_format"] = "raw11";
  j["frames"] = index_.size();
  if (auto s = write_file_atomic(dir_ / kSidecarName, j.dump(2) + "\n"); !s) return s;
  std::string index;
  for (const std::string& name : index_) index += name + "\n";
  return write_file_atomic(dir_ / "INDEX.txt", index);
}

Result<std::unique_ptr<ReplaySource>> ReplaySource::open(const std::filesystem::path& dir) {
  std::unique_ptr<ReplaySource> src(new ReplaySource());
  auto info = read_sidecar(dir, src->sidecar_text_);
  if (!info) return std::move(info).error();
  src->info_ = *info;
  auto index = read_file_limited(dir / "INDEX.txt", kMaxIndexBytes);
  if (!index) return rec_error(ErrorCode::kNotFound, (dir / "INDEX.txt").string() + " is missing or unreadable");
  const Intrinsics& K = src->info_.intrinsics;
  const std::uintmax_t expected = header_for(K.width, K.height).size() + 2ull * static_cast<std::uintmax_t>(K.width) *
                                                                            static_cast<std::uintmax_t>(K.height);
  std::istringstream lines(*index);
  std::string line;
  int line_no = 0;
  while (std::getline(lines, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    char type = 0;
    FrameFile f{};
    if (!parse_frame_name(line, type, f.time_s, f.timestamp)) {
      return rec_error(ErrorCode::kParse, "INDEX.txt line " + std::to_string(line_no) + ": '" + line +
                                              "' is not <type>-<seconds>-<timestamp>...");
    }
    if (type != 'd') continue;  // fakenect-record also lists RGB ('r') and accelerometer ('a') files
    if (line.find('/') != std::string::npos) {
      return rec_error(ErrorCode::kParse, "INDEX.txt line " + std::to_string(line_no) + " names a path outside the recording");
    }
    f.path = (dir / line).string();
    std::error_code ec;
    const std::uintmax_t size = std::filesystem::file_size(f.path, ec);
    if (ec) return rec_error(ErrorCode::kNotFound, "frame file " + f.path + " listed in INDEX.txt is missing");
    if (size != expected) {
      return rec_error(ErrorCode::kParse, "frame file " + f.path + " has " + std::to_string(size) + " bytes, expected " +
                                              std::to_string(expected) + " for " + std::to_string(K.width) + "x" +
                                              std::to_string(K.height));
    }
    if (src->frames_.size() >= kMaxFrames) return rec_error(ErrorCode::kOutOfRange, "more than 100000 depth frames");
    src->frames_.push_back(std::move(f));
  }
  if (src->frames_.empty()) return rec_error(ErrorCode::kNotFound, (dir / "INDEX.txt").string() + " lists no depth frame");
  src->buffer_.resize(static_cast<std::size_t>(expected));
  return src;
}

Result<std::optional<FrameMeta>> ReplaySource::read(std::span<std::uint16_t> raw) {
  if (next_ >= frames_.size()) return std::optional<FrameMeta>{};
  const FrameFile& f = frames_[next_];
  const Intrinsics& K = info_.intrinsics;
  const std::size_t n = static_cast<std::size_t>(K.width) * static_cast<std::size_t>(K.height);
  if (raw.size() != n) return rec_error(ErrorCode::kInvalidArgument, "read buffer does not match the frame size");
  const int fd = ::open(f.path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return rec_error(ErrorCode::kIo, "cannot open " + f.path + ": " + std::strerror(errno));
  std::size_t got = 0;
  while (got < buffer_.size()) {
    const ssize_t r = ::read(fd, buffer_.data() + got, buffer_.size() - got);
    if (r <= 0) break;
    got += static_cast<std::size_t>(r);
  }
  ::close(fd);
  if (got != buffer_.size()) return rec_error(ErrorCode::kParse, f.path + " is truncated");
  const std::string header = header_for(K.width, K.height);
  if (std::memcmp(buffer_.data(), header.data(), header.size()) != 0) {
    return rec_error(ErrorCode::kParse, f.path + ": header is not '" + header.substr(0, header.size() - 1) + "'");
  }
  const auto* bytes = reinterpret_cast<const unsigned char*>(buffer_.data() + header.size());
  for (std::size_t i = 0; i < n; ++i) {
    const auto v = static_cast<std::uint16_t>(bytes[2 * i] | (bytes[2 * i + 1] << 8));
    if (v > kKinectNoData) {
      return rec_error(ErrorCode::kParse, f.path + ": pixel " + std::to_string(i) + " has value " + std::to_string(v) +
                                              ", beyond 11-bit disparity");
    }
    raw[i] = v;
  }
  FrameMeta meta;
  meta.index = static_cast<std::int64_t>(next_);
  meta.time_s = f.time_s;
  meta.timestamp = f.timestamp;
  ++next_;
  return std::optional<FrameMeta>{meta};
}

}  // namespace fm
