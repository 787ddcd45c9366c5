// The LED keys of facemorphd's configuration: parsing, the canonical text, and errors that
// name the key, the value and what is wrong.
#include "drivers/leds/led_config.h"

#include <gtest/gtest.h>

#include <string>

namespace fm {
namespace {

std::vector<LedLine> role(const LedLines& l, LedRole r) { return l[static_cast<std::size_t>(r)]; }

TEST(LedConfig, Defaults) {
  const LedConfig cfg;
  EXPECT_EQ(cfg.backend, LedBackend::kGpiod);
  EXPECT_EQ(led_config_value(cfg, "leds"), "gpiod");
  EXPECT_EQ(led_config_value(cfg, "led_chip"), "gpiochip0");
  EXPECT_EQ(led_config_value(cfg, "led_lines"), "green:17,amber:27,red:22");
  EXPECT_EQ(led_config_value(cfg, "sensor"), "");
  EXPECT_EQ(std::vector<std::string>(led_config_keys().begin(), led_config_keys().end()),
            (std::vector<std::string>{"leds", "led_chip", "led_lines"}));
  EXPECT_TRUE(is_led_config_key("led_lines"));
  EXPECT_FALSE(is_led_config_key("led"));
}

TEST(LedConfig, LinesParse) {
  auto l = parse_led_lines(" red:!22 , green:17,yellow:27:active_low");
  ASSERT_TRUE(l.ok()) << l.error().message;
  EXPECT_EQ(role(*l, LedRole::kGreen), (std::vector<LedLine>{{17, false}}));
  EXPECT_EQ(role(*l, LedRole::kAmber), (std::vector<LedLine>{{27, true}}));
  EXPECT_EQ(role(*l, LedRole::kRed), (std::vector<LedLine>{{22, true}}));
  EXPECT_EQ(format_led_lines(*l), "green:17,amber:!27,red:!22");
}

TEST(LedConfig, ASingleRgbLedMixesAmberFromRedAndGreen) {
  auto l = parse_led_lines("red:!5,green:!6,amber:!5+!6");
  ASSERT_TRUE(l.ok()) << l.error().message;
  EXPECT_EQ(role(*l, LedRole::kAmber), (std::vector<LedLine>{{5, true}, {6, true}}));
  EXPECT_EQ(format_led_lines(*l), "green:!6,amber:!5+!6,red:!5");
}

TEST(LedConfig, ARoleMayBeMissing) {
  auto l = parse_led_lines("green:4,red:5");
  ASSERT_TRUE(l.ok()) << l.error().message;
  EXPECT_TRUE(role(*l, LedRole::kAmber).empty());
  EXPECT_EQ(format_led_lines(*l), "green:4,red:5");
}

TEST(LedConfig, TheCanonicalTextRoundTrips) {
  LedConfig cfg;
  for (const char* text : {"green:17,amber:27,red:22", "green:!1+2,amber:3", "red:0", "green:65535"}) {
    ASSERT_TRUE(apply_led_setting(cfg, "led_lines", text).ok()) << text;
    EXPECT_EQ(led_config_value(cfg, "led_lines"), text);
  }
}

struct BadLines {
  const char* text;
  const char* why;  // the message ends with this
};

TEST(LedConfig, LinesErrorsNameTheValueAndTheProblem) {
  const BadLines cases[] = {
      {"", "no LED given (want e.g. green:17,amber:27,red:22)"},
      {"blue:5", "unknown LED role 'blue' (want green, amber or red)"},
      {"green:x", "green line offset 'x' is not a number in [0, 65535] (optionally prefixed with ! for active-low)"},
      {"green:-1", "green line offset '-1' is not a number in [0, 65535] (optionally prefixed with ! for active-low)"},
      {"green:70000", "green line offset '70000' is not a number in [0, 65535] (optionally prefixed with ! for active-low)"},
      {"green:", "green line offset '' is not a number in [0, 65535] (optionally prefixed with ! for active-low)"},
      {"green:1+", "green line offset '' is not a number in [0, 65535] (optionally prefixed with ! for active-low)"},
      {"green", "'green' is not ROLE:LINE[+LINE...][:active_low] (want e.g. green:17,amber:27,red:22)"},
      {"green:1:active_low:x", "'green:1:active_low:x' is not ROLE:LINE[+LINE...][:active_low] (want e.g. green:17,amber:27,red:22)"},
      {"green:1:inverted", "unknown marker 'inverted' after green (only active_low)"},
      {"green:1,,red:2", "an empty entry (want e.g. green:17,amber:27,red:22)"},
      {"green:1,green:2", "green is given twice"},
      {"amber:1,yellow:2", "amber is given twice"},
      {"amber:3+3", "amber names line 3 twice"},
      {"amber:1+2+3+4+5", "amber has more than 4 lines"},
      {"red:!5,green:6,amber:5+6", "line 5 is active-low in red but not in amber"},
  };
  for (const BadLines& c : cases) {
    auto l = parse_led_lines(c.text);
    ASSERT_FALSE(l.ok()) << c.text;
    EXPECT_EQ(l.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(l.error().message, std::string("led_lines = '") + c.text + "': " + c.why);
    LedConfig cfg;
    const LedConfig before = cfg;
    auto s = apply_led_setting(cfg, "led_lines", c.text);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.error().message, l.error().message);
    EXPECT_EQ(cfg, before) << "a bad value must leave the configuration as it was";
  }
}

TEST(LedConfig, BackendAndChip) {
  LedConfig cfg;
  for (const char* b : {"none", "log", "gpiod"}) {
    ASSERT_TRUE(apply_led_setting(cfg, "leds", b).ok());
    EXPECT_EQ(led_config_value(cfg, "leds"), b);
  }
  auto s = apply_led_setting(cfg, "leds", "sysfs");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "leds = 'sysfs': must be one of gpiod log none");
  ASSERT_TRUE(apply_led_setting(cfg, "led_chip", "pinctrl-bcm2711").ok());
  EXPECT_EQ(cfg.chip, "pinctrl-bcm2711");
  s = apply_led_setting(cfg, "led_chip", " ");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "led_chip = ' ': must name a GPIO chip (gpiochipN, N, /dev/gpiochipN or a label)");
  s = apply_led_setting(cfg, "socket", "x");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kNotFound);
}

TEST(LedConfig, MakesTheConfiguredBackend) {
  LedConfig cfg;
  cfg.backend = LedBackend::kNone;
  auto none = make_status_leds(cfg, nullptr);
  ASSERT_TRUE(none.ok());
  EXPECT_EQ((*none)->describe(), "none");
  cfg.backend = LedBackend::kLog;
  EXPECT_FALSE(make_status_leds(cfg, nullptr).ok());
  std::vector<std::string> lines;
  auto log = make_status_leds(cfg, [&](std::string_view l) { lines.emplace_back(l); });
  ASSERT_TRUE(log.ok());
  (*log)->state_shown(LedState::kDone, 0);
  EXPECT_EQ(lines, (std::vector<std::string>{"leds: done (done: scan stored)"}));
}

TEST(LedConfig, AChipThatCannotOpenDegradesToNoLeds) {
  // What the daemon does at start: the configured LEDs, else none and the reason.
  LedConfig cfg;
  cfg.chip = "gpiochip977";
  OpenedLeds opened = open_status_leds(cfg, nullptr);
  ASSERT_NE(opened.leds, nullptr);
  EXPECT_EQ(opened.leds->describe(), "none");
  ASSERT_TRUE(opened.degraded.has_value());
  EXPECT_EQ(opened.degraded->code, ErrorCode::kNotFound);
  EXPECT_TRUE(opened.degraded->message.starts_with("leds: no GPIO chip gpiochip977 (/dev/gpiochip977): "))
      << opened.degraded->message;
  cfg.backend = LedBackend::kNone;
  opened = open_status_leds(cfg, nullptr);
  EXPECT_FALSE(opened.degraded.has_value());
}

}  // namespace
}  // namespace fm
