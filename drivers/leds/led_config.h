// The LED settings of facemorphd's configuration file, and the LEDs they make. The daemon's
// config (daemon/config.cpp) hands these three keys to apply_led_setting():
//
//   leds      = gpiod | log | none          default gpiod
//   led_chip  = gpiochip0                   default gpiochip0; a name (gpiochipN), a number (N),
//                                           a path (/dev/gpiochipN) or a chip label
//   led_lines = green:17,amber:27,red:22    default that (Raspberry Pi header pins 11, 13, 15)
//
// led_lines: ROLE:LINES[:active_low] separated by commas, ROLE one of green, amber (alias
// yellow), red; LINES one or more line offsets of led_chip joined by '+', each optionally
// prefixed with '!' for an active-low line (lit when driven low: LEDs wired to 3.3 V). The
// suffix :active_low marks all of the role's lines. A role may be left out (a board without
// that LED; the states that need it show less, see README "Status LEDs"). Several lines for
// one role mix a colour: a single RGB LED is `red:5,green:6,amber:5+6` (common anode:
// `red:!5,green:!6,amber:!5+!6`). A line shared by two roles is lit when either role is.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "algo/core/result.h"
#include "drivers/leds/led_pattern.h"
#include "drivers/leds/status_leds.h"

namespace fm {

enum class LedBackend : std::uint8_t { kNone, kLog, kGpiod };
const char* led_backend_name(LedBackend b) noexcept;  // "none", "log", "gpiod"

struct LedLine {
  std::uint32_t offset = 0;  // on the chip
  bool active_low = false;
  friend bool operator==(const LedLine&, const LedLine&) = default;
};

// By role (LedRole order): the lines that light it; empty = the board has no such LED.
using LedLines = std::array<std::vector<LedLine>, kNumLedRoles>;

inline constexpr std::size_t kMaxLinesPerLed = 4;
inline constexpr std::uint32_t kMaxLedLineOffset = 65535;

LedLines default_led_lines();  // green:17, amber:27, red:22

struct LedConfig {
  LedBackend backend = LedBackend::kGpiod;
  std::string chip = "gpiochip0";
  LedLines lines = default_led_lines();
  friend bool operator==(const LedConfig&, const LedConfig&) = default;
};

// "leds", "led_chip", "led_lines", in the documented order.
const std::array<const char*, 3>& led_config_keys() noexcept;
bool is_led_config_key(std::string_view key) noexcept;

// One setting, from the file's text. Errors (kInvalidArgument) name the key, the value and
// what is wrong, in daemon/config.cpp's form: "led_lines = 'blue:5': unknown LED role 'blue'
// (want green, amber or red)". A key that is not an LED key: kNotFound. On an error cfg is
// left as it was.
Status apply_led_setting(LedConfig& cfg, std::string_view key, std::string_view value);

// The value of an LED key as the file would hold it (for --check-config; round-trips through
// apply_led_setting). "" for a key that is not an LED key.
std::string led_config_value(const LedConfig& cfg, std::string_view key);

// led_lines' value, parsed and checked (see above). Errors as apply_led_setting's.
Result<LedLines> parse_led_lines(std::string_view text);
// The canonical text: "green:17,amber:27,red:!22" (roles in order, '!' per active-low line).
std::string format_led_lines(const LedLines& lines);

// The LEDs `cfg` asks for. Errors: make_gpiod_leds's (gpiod_leds.h), one line each.
// sink: where the log backend writes (required for kLog).
Result<std::unique_ptr<StatusLeds>> make_status_leds(const LedConfig& cfg, LedLogSink sink);

// What the daemon calls at start: the configured LEDs, or, if they cannot start (no such
// chip, line busy, no permission), the none backend and the reason: the daemon runs on
// without LEDs and says so in status and the log ("degraded").
struct OpenedLeds {
  std::unique_ptr<StatusLeds> leds;  // never null
  std::optional<Error> degraded;     // set iff the configured backend failed and `leds` is none
};
OpenedLeds open_status_leds(const LedConfig& cfg, LedLogSink sink);

}  // namespace fm
