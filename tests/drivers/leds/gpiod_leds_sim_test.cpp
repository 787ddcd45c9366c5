// GpiodLeds on a simulated GPIO chip (the kernel's gpio-sim, made through configfs), as
// libgpiod's own tests do: the line values, active-low, a shared line, a busy line, the lines
// released. Label hw-sim: it needs root, configfs and the gpio-sim module, which the board or a
// CI VM has and these build machines do not. Without them it exits 77, which ctest reports as
// skipped, saying why. NOT RUN on the machine this was written on (no /sys/kernel/config).
#include <gpiod.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include "drivers/leds/gpiod_leds.h"

namespace fm {
namespace {

constexpr const char* kConfigfs = "/sys/kernel/config/gpio-sim";
constexpr const char* kLabel = "facemorph-leds-test";
constexpr int kLines = 8;

bool write_file(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  return static_cast<bool>(f.flush());
}
std::string read_file(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  std::string s = ss.str();
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

// One gpio-sim device with one bank of kLines lines, labelled kLabel; removed at the end.
class SimChip {
 public:
  SimChip() {
    dir_ = std::string(kConfigfs) + "/facemorph-leds-" + std::to_string(::getpid());
    bank_ = dir_ + "/gpio-bank0";
    ok_ = ::mkdir(dir_.c_str(), 0755) == 0 && ::mkdir(bank_.c_str(), 0755) == 0 &&
          write_file(bank_ + "/num_lines", std::to_string(kLines)) && write_file(bank_ + "/label", kLabel) &&
          write_file(dir_ + "/live", "1");
    if (ok_) {
      chip_name_ = read_file(bank_ + "/chip_name");
      dev_name_ = read_file(dir_ + "/dev_name");
      ok_ = !chip_name_.empty() && !dev_name_.empty();
    }
  }
  ~SimChip() {
    (void)write_file(dir_ + "/live", "0");
    ::rmdir(bank_.c_str());
    ::rmdir(dir_.c_str());
  }
  bool ok() const { return ok_; }
  const std::string& chip_name() const { return chip_name_; }
  // The level the line is driven to (gpio-sim's sim_gpioN/value).
  int value(int offset) const {
    const std::string v =
        read_file("/sys/devices/platform/" + dev_name_ + "/" + chip_name_ + "/sim_gpio" + std::to_string(offset) + "/value");
    return v == "1" ? 1 : v == "0" ? 0 : -1;
  }
  // Who holds the line ("" if nobody), through libgpiod.
  std::string consumer(unsigned int offset) const {
    gpiod_chip* c = gpiod_chip_open(("/dev/" + chip_name_).c_str());
    if (!c) return "?";
    gpiod_line* l = gpiod_chip_get_line(c, offset);
    std::string who;
    if (l && gpiod_line_update(l) == 0 && gpiod_line_is_used(l)) who = gpiod_line_consumer(l) ? gpiod_line_consumer(l) : "";
    gpiod_chip_close(c);
    return who;
  }

 private:
  std::string dir_, bank_, chip_name_, dev_name_;
  bool ok_ = false;
};

LedLevels lv(const char* s) {
  LedLevels l;
  for (std::size_t i = 0; i < kNumLedRoles; ++i) l.lit[i] = s[i] != '.';
  return l;
}

GpiodLedsConfig board(const std::string& chip, const char* lines) {
  GpiodLedsConfig cfg;
  cfg.chip = chip;
  auto parsed = parse_led_lines(lines);
  EXPECT_TRUE(parsed.ok());
  if (parsed.ok()) cfg.lines = *parsed;
  return cfg;
}

TEST(GpiodLedsSim, StartsDarkSetsLevelsAndReleasesTheLines) {
  SimChip sim;
  ASSERT_TRUE(sim.ok());
  for (const std::string& chip : {std::string(kLabel), sim.chip_name(), "/dev/" + sim.chip_name()}) {
    auto leds = make_gpiod_leds(board(chip, "green:1,amber:2,red:!3"));
    ASSERT_TRUE(leds.ok()) << leds.error().message;
    EXPECT_EQ(sim.consumer(1), "facemorphd");
    EXPECT_EQ(sim.consumer(3), "facemorphd");
    EXPECT_EQ(sim.value(1), 0);  // dark from the request on
    EXPECT_EQ(sim.value(2), 0);
    EXPECT_EQ(sim.value(3), 1);  // active-low: dark = high
    ASSERT_TRUE((*leds)->set(lv("G.R"), 0).ok());
    EXPECT_EQ(sim.value(1), 1);
    EXPECT_EQ(sim.value(2), 0);
    EXPECT_EQ(sim.value(3), 0);
    ASSERT_TRUE((*leds)->set(lv(".A."), 0).ok());
    EXPECT_EQ(sim.value(1), 0);
    EXPECT_EQ(sim.value(2), 1);
    EXPECT_EQ(sim.value(3), 1);
    leds->reset();  // drives them dark, then releases (gpio-sim then shows the pull level)
    EXPECT_EQ(sim.consumer(1), "");
    EXPECT_EQ(sim.consumer(3), "");
  }
}

TEST(GpiodLedsSim, AnRgbLedMixesAmber) {
  SimChip sim;
  ASSERT_TRUE(sim.ok());
  auto leds = make_gpiod_leds(board(kLabel, "red:4,green:5,amber:4+5"));
  ASSERT_TRUE(leds.ok()) << leds.error().message;
  ASSERT_TRUE((*leds)->set(lv(".A."), 0).ok());
  EXPECT_EQ(sim.value(4), 1);
  EXPECT_EQ(sim.value(5), 1);
  ASSERT_TRUE((*leds)->set(lv("G.."), 0).ok());
  EXPECT_EQ(sim.value(4), 0);
  EXPECT_EQ(sim.value(5), 1);
  EXPECT_EQ((*leds)->describe(), "gpiod " + sim.chip_name() + " [" + kLabel + "] green:5,amber:4+5,red:4");
}

TEST(GpiodLedsSim, ABusyLineNamesItsConsumer) {
  SimChip sim;
  ASSERT_TRUE(sim.ok());
  gpiod_chip* c = gpiod_chip_open(("/dev/" + sim.chip_name()).c_str());
  ASSERT_NE(c, nullptr);
  gpiod_line* l = gpiod_chip_get_line(c, 2);
  ASSERT_EQ(gpiod_line_request_output(l, "someone-else", 0), 0);
  auto leds = make_gpiod_leds(board(kLabel, "green:1,amber:2,red:3"));
  ASSERT_FALSE(leds.ok());
  EXPECT_EQ(leds.error().code, ErrorCode::kIo);
  EXPECT_EQ(leds.error().message,
            "leds: amber line 2 on " + sim.chip_name() + " [" + kLabel + "] is busy (used by 'someone-else')");
  EXPECT_EQ(sim.consumer(1), "");  // nothing half-requested
  gpiod_chip_close(c);
}

TEST(GpiodLedsSim, ALineBeyondTheChip) {
  SimChip sim;
  ASSERT_TRUE(sim.ok());
  auto leds = make_gpiod_leds(board(kLabel, "green:1,red:8"));
  ASSERT_FALSE(leds.ok());
  EXPECT_EQ(leds.error().message,
            "leds: red line 8 is beyond " + sim.chip_name() + " [" + kLabel + "]'s 8 lines (0-7)");
}

}  // namespace
}  // namespace fm

int main(int argc, char** argv) {
  struct stat st{};
  if (::stat(fm::kConfigfs, &st) != 0) {
    std::printf("SKIPPED: %s is absent (needs configfs and the gpio-sim module: modprobe gpio-sim; the board or a CI VM)\n",
                fm::kConfigfs);
    return 77;
  }
  if (::geteuid() != 0) {
    std::printf("SKIPPED: needs root to make a gpio-sim chip through configfs\n");
    return 77;
  }
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
