// GpiodLeds against the real libgpiod 1.6. This machine has no GPIO chip (and no gpio-sim):
// what runs here is every way of naming a chip that is not there, or a file that is not a
// chip, through the library itself. Lines, values and busy lines: gpiod_leds_sim_test.cpp
// (label hw-sim; root and the gpio-sim module).
#include "drivers/leds/gpiod_leds.h"

#include <glob.h>
#include <gtest/gtest.h>

#include <string>

namespace fm {
namespace {

bool no_gpio_chip_here() {
  glob_t g{};
  const int r = ::glob("/dev/gpiochip*", 0, nullptr, &g);
  ::globfree(&g);
  return r != 0;
}

Error open_error(const std::string& chip) {
  GpiodLedsConfig cfg;
  cfg.chip = chip;
  auto leds = make_gpiod_leds(cfg);
  EXPECT_FALSE(leds.ok()) << chip;
  if (leds.ok()) return make_error(ErrorCode::kInvalidArgument, "opened");
  const Error& e = leds.error();
  EXPECT_EQ(e.message.find('\n'), std::string::npos) << "one line: " << e.message;
  return e;
}

TEST(GpiodLeds, AChipThatDoesNotExistIsAClearError) {
  const std::string here = no_gpio_chip_here() ? "this machine has no GPIO chip (no /dev/gpiochip*)" : "GPIO chips here:";
  // By name, by number, by path: the path it tried and what there is.
  Error e = open_error("gpiochip977");
  EXPECT_EQ(e.code, ErrorCode::kNotFound);
  EXPECT_TRUE(e.message.starts_with("leds: no GPIO chip gpiochip977 (/dev/gpiochip977): " + here)) << e.message;
  e = open_error("977");
  EXPECT_EQ(e.code, ErrorCode::kNotFound);
  EXPECT_TRUE(e.message.starts_with("leds: no GPIO chip 977 (/dev/gpiochip977): " + here)) << e.message;
  e = open_error("/nonexistent/gpiochip0");
  EXPECT_EQ(e.code, ErrorCode::kNotFound);
  EXPECT_TRUE(e.message.starts_with("leds: no GPIO chip /nonexistent/gpiochip0 (/nonexistent/gpiochip0): " + here))
      << e.message;
  // By label.
  e = open_error("facemorph-no-such-chip");
  EXPECT_EQ(e.code, ErrorCode::kNotFound);
  EXPECT_TRUE(e.message.starts_with("leds: no GPIO chip labelled 'facemorph-no-such-chip': " + here)) << e.message;
  if (no_gpio_chip_here()) {
    // The exact message the daemon logs here (and shows in status) for the default chip.
    e = open_error("gpiochip0");
    EXPECT_EQ(e.message, "leds: no GPIO chip gpiochip0 (/dev/gpiochip0): this machine has no GPIO chip (no /dev/gpiochip*)");
  }
}

TEST(GpiodLeds, AFileThatIsNotAChipIsAClearError) {
  Error e = open_error("/dev/null");
  EXPECT_EQ(e.code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(e.message, "leds: /dev/null is not a GPIO chip (Inappropriate ioctl for device)");
  e = open_error("/tmp");
  EXPECT_EQ(e.code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(e.message, "leds: /tmp is not a GPIO chip (Is a directory)");
}

TEST(GpiodLeds, NoLinesOrNoChipNameIsAClearError) {
  GpiodLedsConfig cfg;
  cfg.lines = LedLines{};
  auto leds = make_gpiod_leds(cfg);
  ASSERT_FALSE(leds.ok());
  EXPECT_EQ(leds.error().message, "leds: no LED lines configured (led_lines)");
  cfg = GpiodLedsConfig{};
  cfg.chip = "";
  leds = make_gpiod_leds(cfg);
  ASSERT_FALSE(leds.ok());
  EXPECT_EQ(leds.error().message, "leds: no GPIO chip named (led_chip is empty)");
}

}  // namespace
}  // namespace fm
