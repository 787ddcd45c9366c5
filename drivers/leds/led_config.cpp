#include "drivers/leds/led_config.h"

#include <algorithm>
#include <charconv>
#include <utility>

#include "drivers/leds/gpiod_leds.h"

namespace fm {
namespace {

constexpr std::array<const char*, 3> kKeys = {"leds", "led_chip", "led_lines"};
constexpr const char* kLinesExample = "want e.g. green:17,amber:27,red:22";

Error bad(std::string_view key, std::string_view value, std::string_view why) {
  return make_error(ErrorCode::kInvalidArgument,
                    std::string(key) + " = '" + std::string(value.substr(0, 200)) + "': " + std::string(why));
}

// 'text' (built by appending: g++ 12 reports a false -Wrestrict for "'" + std::string).
std::string quoted(std::string_view text) {
  std::string q(1, '\'');
  q += text;
  q += '\'';
  return q;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// Splits at `sep` (empty pieces kept, so that "a,,b" is reported).
std::vector<std::string_view> split(std::string_view s, char sep) {
  std::vector<std::string_view> parts;
  for (;;) {
    const auto at = s.find(sep);
    parts.push_back(trim(s.substr(0, at)));
    if (at == std::string_view::npos) return parts;
    s.remove_prefix(at + 1);
  }
}

std::optional<LedRole> parse_role(std::string_view name) {
  if (name == "green") return LedRole::kGreen;
  if (name == "amber" || name == "yellow") return LedRole::kAmber;
  if (name == "red") return LedRole::kRed;
  return std::nullopt;
}

// "17" or "!17".
Result<LedLine> parse_line(std::string_view text, std::string_view role_name) {
  LedLine line;
  std::string_view digits = text;
  if (digits.starts_with('!')) {
    line.active_low = true;
    digits = trim(digits.substr(1));
  }
  std::uint32_t v = 0;
  const auto [p, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
  if (digits.empty() || ec != std::errc() || p != digits.data() + digits.size() || v > kMaxLedLineOffset) {
    return make_error(ErrorCode::kInvalidArgument, std::string(role_name) + " line offset " + quoted(text) +
                                                       " is not a number in [0, " + std::to_string(kMaxLedLineOffset) +
                                                       "] (optionally prefixed with ! for active-low)");
  }
  line.offset = v;
  return line;
}

// "amber:5+!6[:active_low]" into lines[role].
Status parse_item(std::string_view item, LedLines& lines) {
  if (item.empty()) return make_error(ErrorCode::kInvalidArgument, std::string("an empty entry (") + kLinesExample + ")");
  const auto parts = split(item, ':');
  if (parts.size() < 2 || parts.size() > 3) {
    return make_error(ErrorCode::kInvalidArgument,
                      quoted(item) + " is not ROLE:LINE[+LINE...][:active_low] (" + kLinesExample + ")");
  }
  const auto role = parse_role(parts[0]);
  if (!role) {
    return make_error(ErrorCode::kInvalidArgument,
                      "unknown LED role " + quoted(parts[0]) + " (want green, amber or red)");
  }
  const bool all_low = parts.size() == 3;
  if (all_low && parts[2] != "active_low") {
    return make_error(ErrorCode::kInvalidArgument,
                      "unknown marker " + quoted(parts[2]) + " after " + std::string(parts[0]) + " (only active_low)");
  }
  auto& mine = lines[static_cast<std::size_t>(*role)];
  const char* role_name = led_role_name(*role);
  if (!mine.empty()) return make_error(ErrorCode::kInvalidArgument, std::string(role_name) + " is given twice");
  const auto offsets = split(parts[1], '+');
  if (offsets.size() > kMaxLinesPerLed) {
    return make_error(ErrorCode::kInvalidArgument, std::string(role_name) + " has more than " +
                                                       std::to_string(kMaxLinesPerLed) + " lines");
  }
  for (std::string_view text : offsets) {
    auto line = parse_line(text, role_name);
    if (!line) return std::move(line).error();
    line->active_low = line->active_low || all_low;
    const bool dup = std::any_of(mine.begin(), mine.end(), [&](const LedLine& l) { return l.offset == line->offset; });
    if (dup) {
      return make_error(ErrorCode::kInvalidArgument,
                        std::string(role_name) + " names line " + std::to_string(line->offset) + " twice");
    }
    mine.push_back(*line);
  }
  return {};
}

// A line shared by two roles must be wired one way.
Status check_shared_lines(const LedLines& lines) {
  for (std::size_t a = 0; a < kNumLedRoles; ++a) {
    for (std::size_t b = a + 1; b < kNumLedRoles; ++b) {
      for (const LedLine& la : lines[a]) {
        for (const LedLine& lb : lines[b]) {
          if (la.offset == lb.offset && la.active_low != lb.active_low) {
            return make_error(ErrorCode::kInvalidArgument,
                              "line " + std::to_string(la.offset) + " is active-low in " +
                                  led_role_name(la.active_low ? kLedRoles[a] : kLedRoles[b]) + " but not in " +
                                  led_role_name(la.active_low ? kLedRoles[b] : kLedRoles[a]));
          }
        }
      }
    }
  }
  return {};
}

}  // namespace

const char* led_backend_name(LedBackend b) noexcept {
  switch (b) {
    case LedBackend::kNone: return "none";
    case LedBackend::kLog: return "log";
    case LedBackend::kGpiod: return "gpiod";
  }
  return "?";
}

LedLines default_led_lines() {
  LedLines l;
  l[static_cast<std::size_t>(LedRole::kGreen)] = {{17, false}};
  l[static_cast<std::size_t>(LedRole::kAmber)] = {{27, false}};
  l[static_cast<std::size_t>(LedRole::kRed)] = {{22, false}};
  return l;
}

const std::array<const char*, 3>& led_config_keys() noexcept { return kKeys; }

bool is_led_config_key(std::string_view key) noexcept {
  return std::any_of(kKeys.begin(), kKeys.end(), [&](const char* k) { return key == k; });
}

Result<LedLines> parse_led_lines(std::string_view text) {
  const std::string_view key = "led_lines";
  const std::string_view body = trim(text);
  if (body.empty()) return bad(key, text, std::string("no LED given (") + kLinesExample + ")");
  LedLines lines;
  for (std::string_view item : split(body, ',')) {
    if (Status s = parse_item(item, lines); !s) return bad(key, text, s.error().message);
  }
  if (Status s = check_shared_lines(lines); !s) return bad(key, text, s.error().message);
  return lines;
}

std::string format_led_lines(const LedLines& lines) {
  std::string s;
  for (LedRole r : kLedRoles) {
    const auto& mine = lines[static_cast<std::size_t>(r)];
    if (mine.empty()) continue;
    if (!s.empty()) s += ',';
    s += led_role_name(r);
    s += ':';
    for (std::size_t i = 0; i < mine.size(); ++i) {
      if (i > 0) s += '+';
      if (mine[i].active_low) s += '!';
      s += std::to_string(mine[i].offset);
    }
  }
  return s;
}

Status apply_led_setting(LedConfig& cfg, std::string_view key, std::string_view value) {
  if (key == "leds") {
    for (LedBackend b : {LedBackend::kGpiod, LedBackend::kLog, LedBackend::kNone}) {
      if (value == led_backend_name(b)) {
        cfg.backend = b;
        return {};
      }
    }
    return bad(key, value, "must be one of gpiod log none");
  }
  if (key == "led_chip") {
    if (trim(value).empty()) return bad(key, value, "must name a GPIO chip (gpiochipN, N, /dev/gpiochipN or a label)");
    cfg.chip = std::string(trim(value));
    return {};
  }
  if (key == "led_lines") {
    auto lines = parse_led_lines(value);
    if (!lines) return std::move(lines).error();
    cfg.lines = std::move(*lines);
    return {};
  }
  return make_error(ErrorCode::kNotFound, std::string(key) + ": not an LED setting");
}

std::string led_config_value(const LedConfig& cfg, std::string_view key) {
  if (key == "leds") return led_backend_name(cfg.backend);
  if (key == "led_chip") return cfg.chip;
  if (key == "led_lines") return format_led_lines(cfg.lines);
  return "";
}

Result<std::unique_ptr<StatusLeds>> make_status_leds(const LedConfig& cfg, LedLogSink sink) {
  switch (cfg.backend) {
    case LedBackend::kNone: return make_none_leds();
    case LedBackend::kLog:
      if (!sink) return make_error(ErrorCode::kInvalidArgument, "leds = log: no log sink given");
      return make_log_leds(std::move(sink));
    case LedBackend::kGpiod: return make_gpiod_leds(GpiodLedsConfig{cfg.chip, cfg.lines, "facemorphd"});
  }
  return make_error(ErrorCode::kInvalidArgument, "leds: unknown backend");
}

OpenedLeds open_status_leds(const LedConfig& cfg, LedLogSink sink) {
  auto made = make_status_leds(cfg, std::move(sink));
  if (made) return OpenedLeds{std::move(*made), std::nullopt};
  return OpenedLeds{make_none_leds(), std::move(made).error()};
}

}  // namespace fm
