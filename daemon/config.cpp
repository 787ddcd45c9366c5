#include "daemon/config.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <functional>

#include "storage/files/atomic_write.h"

namespace fm::daemon {
namespace {

Error bad(std::string_view key, std::string_view value, std::string_view want) {
  return make_error(ErrorCode::kInvalidArgument,
                    std::string(key) + " = '" + std::string(value.substr(0, 200)) + "': " + std::string(want));
}

bool to_double(std::string_view s, double& out) {
  const std::string t(s);
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (t.empty() || end != t.c_str() + t.size() || !std::isfinite(v)) return false;
  out = v;
  return true;
}

bool to_long(std::string_view s, long long& out, int base = 10) {
  long long v = 0;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v, base);
  if (ec != std::errc() || p != s.data() + s.size() || s.empty()) return false;
  out = v;
  return true;
}

std::string fmt_double(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

using Setter = std::function<Status(DaemonConfig&, std::string_view key, std::string_view value)>;
using Getter = std::function<std::string(const DaemonConfig&)>;
struct Key {
  const char* name;
  Setter set;
  Getter get;
};

Key text_key(const char* name, std::string DaemonConfig::*m, bool may_be_empty = true) {
  return {name,
          [m, may_be_empty](DaemonConfig& c, std::string_view k, std::string_view v) -> Status {
            if (!may_be_empty && v.empty()) return bad(k, v, "must not be empty");
            c.*m = std::string(v);
            return {};
          },
          [m](const DaemonConfig& c) { return c.*m; }};
}

Key choice_key(const char* name, std::string DaemonConfig::*m, std::vector<std::string> choices) {
  return {name,
          [m, choices](DaemonConfig& c, std::string_view k, std::string_view v) -> Status {
            for (const auto& ch : choices) {
              if (v == ch) {
                c.*m = std::string(v);
                return {};
              }
            }
            std::string want = "must be one of";
            for (const auto& ch : choices) want += " " + ch;
            return bad(k, v, want);
          },
          [m](const DaemonConfig& c) { return c.*m; }};
}

template <typename T>
Key int_key(const char* name, T DaemonConfig::*m, long long lo, long long hi) {
  return {name,
          [m, lo, hi](DaemonConfig& c, std::string_view k, std::string_view v) -> Status {
            long long x = 0;
            if (!to_long(v, x) || x < lo || x > hi) {
              return bad(k, v, "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
            }
            c.*m = static_cast<T>(x);
            return {};
          },
          [m](const DaemonConfig& c) { return std::to_string(c.*m); }};
}

Key double_key(const char* name, double DaemonConfig::*m, double lo, double hi) {
  return {name,
          [m, lo, hi](DaemonConfig& c, std::string_view k, std::string_view v) -> Status {
            double x = 0;
            if (!to_double(v, x) || x < lo || x > hi) return bad(k, v, "must be a number in [" + fmt_double(lo) + ", " + fmt_double(hi) + "]");
            c.*m = x;
            return {};
          },
          [m](const DaemonConfig& c) { return fmt_double(c.*m); }};
}

const std::vector<Key>& keys() {
  static const std::vector<Key> k = [] {
    std::vector<Key> v;
    v.push_back({"sensor",
                 [](DaemonConfig& c, std::string_view key, std::string_view val) -> Status {
                   const bool ok = val == "auto" || val.starts_with("auto:") || val == "freenect" || val.starts_with("freenect:") || val == "openni2" ||
                                   val.starts_with("openni2:") || (val.starts_with("replay:") && val.size() > 7) ||
                                   (val.starts_with("oni:") && val.size() > 4);
                   if (!ok) return bad(key, val, "must be replay:DIR, oni:FILE, freenect[:SERIAL], openni2[:URI] or auto[:SERIAL]");
                   c.sensor = std::string(val);
                   return {};
                 },
                 [](const DaemonConfig& c) { return c.sensor; }});
    v.push_back(text_key("intrinsics", &DaemonConfig::intrinsics));
    for (const char* name : led_config_keys()) {  // parsed and checked by drivers/leds
      v.push_back({name,
                   [](DaemonConfig& c, std::string_view key, std::string_view val) { return apply_led_setting(c.leds, key, val); },
                   [name](const DaemonConfig& c) { return led_config_value(c.leds, name); }});
    }
    v.push_back(text_key("state_dir", &DaemonConfig::state_dir, false));
    v.push_back(text_key("socket", &DaemonConfig::socket, false));
    v.push_back({"socket_mode",
                 [](DaemonConfig& c, std::string_view key, std::string_view val) -> Status {
                   long long m = 0;
                   if (!to_long(val, m, 8) || m < 0 || m > 0777) return bad(key, val, "must be an octal mode, e.g. 0660");
                   c.socket_mode = static_cast<std::uint32_t>(m);
                   return {};
                 },
                 [](const DaemonConfig& c) {
                   char buf[16];
                   std::snprintf(buf, sizeof buf, "%04o", c.socket_mode);
                   return std::string(buf);
                 }});
    v.push_back(text_key("socket_group", &DaemonConfig::socket_group));
    v.push_back(text_key("user_group", &DaemonConfig::user_group));
    v.push_back(text_key("admin_group", &DaemonConfig::admin_group));
    v.push_back(int_key("max_clients", &DaemonConfig::max_clients, 1, 1024));
    v.push_back(double_key("client_idle_timeout_s", &DaemonConfig::client_idle_timeout_s, 1, 86400));
    v.push_back(double_key("client_request_timeout_s", &DaemonConfig::client_request_timeout_s, 0.1, 3600));
    v.push_back(int_key("state_min_free_mb", &DaemonConfig::state_min_free_mb, 0, 1 << 30));
    v.push_back(int_key("worker_nice", &DaemonConfig::worker_nice, 0, 19));
    v.push_back(int_key("client_output_limit_bytes", &DaemonConfig::client_output_limit_bytes, 65536, 1 << 30));
    v.push_back(int_key("scan_frames", &DaemonConfig::scan_frames, 10, 900));
    v.push_back(double_key("head_wait_s", &DaemonConfig::head_wait_s, 1, 600));
    v.push_back(double_key("sensor_timeout_s", &DaemonConfig::sensor_timeout_s, 0.1, 60));
    v.push_back(choice_key("hotplug", &DaemonConfig::hotplug, {"on", "off"}));
    v.push_back(double_key("replay_rate_hz", &DaemonConfig::replay_rate_hz, 0, 120));
    v.push_back(int_key("frame_ring", &DaemonConfig::frame_ring, 2, 16));
    v.push_back(choice_key("head_finder", &DaemonConfig::head_finder, {"pose", "roi"}));
    v.push_back(text_key("shape_model", &DaemonConfig::shape_model));
    v.push_back(text_key("pose_model", &DaemonConfig::pose_model));
    v.push_back(choice_key("geodesic", &DaemonConfig::geodesic, {"exact", "dijkstra"}));
    v.push_back(double_key("lambda_nose", &DaemonConfig::lambda_nose, 0, 3));
    v.push_back(double_key("lambda_chin", &DaemonConfig::lambda_chin, 0, 3));
    v.push_back(choice_key("log_level", &DaemonConfig::log_level, {"error", "warning", "notice", "info", "debug"}));
    v.push_back(text_key("profile_json", &DaemonConfig::profile_json));
    return v;
  }();
  return k;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

}  // namespace

Status apply_setting(DaemonConfig& cfg, std::string_view key, std::string_view value) {
  for (const Key& k : keys()) {
    if (key == k.name) return k.set(cfg, key, value);
  }
  return make_error(ErrorCode::kInvalidArgument, "unknown setting '" + std::string(key.substr(0, 64)) + "'");
}

Status parse_config(std::string_view text, std::string_view origin, DaemonConfig& cfg) {
  int line_no = 0;
  while (!text.empty()) {
    const std::size_t nl = text.find('\n');
    std::string_view line = text.substr(0, nl);
    text = nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
    ++line_no;
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    line = trim(line);
    if (line.empty()) continue;
    const std::size_t eq = line.find('=');
    const std::string where = std::string(origin) + ":" + std::to_string(line_no) + ": ";
    if (eq == std::string_view::npos) return make_error(ErrorCode::kParse, where + "expected 'key = value'");
    if (auto s = apply_setting(cfg, trim(line.substr(0, eq)), trim(line.substr(eq + 1))); !s) {
      return make_error(ErrorCode::kParse, where + s.error().message);
    }
  }
  return {};
}

Status load_config_file(const std::filesystem::path& path, bool required, DaemonConfig& cfg) {
  std::error_code ec;
  if (!required && !std::filesystem::exists(path, ec)) return {};
  auto text = read_file_limited(path, 1 << 20);
  if (!text) return std::move(text).error();
  return parse_config(*text, path.string(), cfg);
}

std::vector<std::string> config_keys() {
  std::vector<std::string> out;
  for (const Key& k : keys()) out.emplace_back(k.name);
  return out;
}

std::string config_value(const DaemonConfig& cfg, std::string_view key) {
  for (const Key& k : keys()) {
    if (key == k.name) return k.get(cfg);
  }
  return {};
}

}  // namespace fm::daemon
