#include "drivers/leds/gpiod_leds.h"

#include <dirent.h>
#include <gpiod.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>
#include <vector>

namespace fm {
namespace {

struct ChipCloser {
  void operator()(gpiod_chip* c) const noexcept { gpiod_chip_close(c); }
};
using ChipPtr = std::unique_ptr<gpiod_chip, ChipCloser>;

// 'text' (built by appending: g++ 12 reports a false -Wrestrict for "'" + std::string).
std::string quoted(std::string_view text) {
  std::string q(1, '\'');
  q += text;
  q += '\'';
  return q;
}

bool all_digits(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// The chips /dev has, for error messages: "gpiochip0 [pinctrl-bcm2711, 58 lines], gpiochip1
// [no access]"; or that there are none. Reads /dev itself: libgpiod 1.6's chip iterator gives
// up on the first chip it cannot open.
std::string chips_here() {
  std::vector<std::string> names;
  if (DIR* d = ::opendir("/dev")) {
    while (const dirent* e = ::readdir(d)) {
      const std::string_view n = e->d_name;
      if (n.starts_with("gpiochip") && all_digits(n.substr(8))) names.emplace_back(n);
    }
    ::closedir(d);
  }
  if (names.empty()) return "this machine has no GPIO chip (no /dev/gpiochip*)";
  std::sort(names.begin(), names.end());
  std::string s = "GPIO chips here:";
  for (const std::string& n : names) {
    s += " " + n + " [";
    if (ChipPtr c{gpiod_chip_open(("/dev/" + n).c_str())}) {
      s += std::string(gpiod_chip_label(c.get())) + ", " + std::to_string(gpiod_chip_num_lines(c.get())) + " lines]";
    } else {
      s += std::string(std::strerror(errno)) + "]";
    }
  }
  return s;
}

// What led_chip says, opened; the path it means for messages.
Result<ChipPtr> open_chip(const std::string& spec) {
  if (spec.empty()) return make_error(ErrorCode::kInvalidArgument, "leds: no GPIO chip named (led_chip is empty)");
  std::string path;
  bool by_label = false;
  if (spec.front() == '/') {
    path = spec;
  } else if (all_digits(spec)) {
    path = "/dev/gpiochip" + spec;
  } else if (spec.starts_with("gpiochip") && all_digits(std::string_view(spec).substr(8))) {
    path = "/dev/" + spec;
  } else {
    by_label = true;
  }
  errno = 0;
  ChipPtr chip{by_label ? gpiod_chip_open_by_label(spec.c_str()) : gpiod_chip_open(path.c_str())};
  if (chip) return chip;
  const int err = errno;
  const std::string what = by_label ? "GPIO chip labelled " + quoted(spec) : "GPIO chip " + spec + " (" + path + ")";
  switch (err) {
    case ENOENT:
      return make_error(ErrorCode::kNotFound, "leds: no " + what + ": " + chips_here());
    case EACCES:
    case EPERM:
      return make_error(ErrorCode::kIo, "leds: " + what + ": permission denied (facemorphd needs read-write access: "
                                                          "a udev rule giving it to group facemorph, and DeviceAllow=" +
                                            (by_label ? std::string("/dev/gpiochipN") : path) + " rw in the unit)");
    case ENOTTY:
    case ENODEV:
    case EISDIR:
    case EINVAL:
      return make_error(ErrorCode::kInvalidArgument,
                        "leds: " + (by_label ? what : path) + " is not a GPIO chip (" + std::strerror(err) + ")");
    default:
      return make_error(ErrorCode::kIo, "leds: cannot open " + what + ": " + std::strerror(err));
  }
}

class GpiodLeds final : public StatusLeds {
 public:
  GpiodLeds(ChipPtr chip, std::vector<LedLine> lines, std::array<std::vector<std::size_t>, kNumLedRoles> role_lines,
            std::string where, std::string description)
      : chip_(std::move(chip)),
        lines_(std::move(lines)),
        role_lines_(std::move(role_lines)),
        values_(lines_.size(), 0),
        where_(std::move(where)),
        description_(std::move(description)) {
    gpiod_line_bulk_init(&bulk_);
  }
  ~GpiodLeds() override {
    if (!requested_) return;
    (void)write(LedLevels{});  // dark; errors swallowed (STYLE G10.4)
    gpiod_line_release_bulk(&bulk_);
  }
  GpiodLeds(const GpiodLeds&) = delete;
  GpiodLeds& operator=(const GpiodLeds&) = delete;

  // All lines as outputs, dark, in one request.
  Status request(const std::string& consumer) {
    std::vector<unsigned int> offsets;
    for (const LedLine& l : lines_) offsets.push_back(l.offset);
    if (gpiod_chip_get_lines(chip_.get(), offsets.data(), static_cast<unsigned int>(offsets.size()), &bulk_) != 0) {
      return make_error(ErrorCode::kIo, "leds: " + where_ + ": cannot get lines " + offsets_text() + ": " + std::strerror(errno));
    }
    fill_values(LedLevels{});
    const gpiod_line_request_config rc{consumer.c_str(), GPIOD_LINE_REQUEST_DIRECTION_OUTPUT, 0};
    if (gpiod_line_request_bulk(&bulk_, &rc, values_.data()) != 0) return request_error(errno);
    requested_ = true;
    return {};
  }

  Status set(const LedLevels& levels, std::int64_t) override { return write(levels); }
  std::string describe() const override { return description_; }

 private:
  void fill_values(const LedLevels& levels) {
    std::fill(values_.begin(), values_.end(), 0);
    for (std::size_t r = 0; r < kNumLedRoles; ++r) {
      if (!levels.lit[r]) continue;
      for (std::size_t i : role_lines_[r]) values_[i] = 1;
    }
    for (std::size_t i = 0; i < lines_.size(); ++i) {
      if (lines_[i].active_low) values_[i] = values_[i] ? 0 : 1;
    }
  }

  Status write(const LedLevels& levels) {
    fill_values(levels);
    if (gpiod_line_set_value_bulk(&bulk_, values_.data()) != 0) {
      return make_error(ErrorCode::kIo, "leds: " + where_ + ": setting lines " + offsets_text() + " failed: " + std::strerror(errno));
    }
    return {};
  }

  // Which line is busy and who holds it, when the kernel says so.
  Error request_error(int err) {
    if (err == EBUSY) {
      for (unsigned int i = 0; i < bulk_.num_lines; ++i) {
        gpiod_line* line = bulk_.lines[i];
        if (gpiod_line_update(line) != 0 || !gpiod_line_is_used(line)) continue;
        const char* who = gpiod_line_consumer(line);
        return make_error(ErrorCode::kIo, "leds: " + role_of(i) + " line " + std::to_string(lines_[i].offset) + " on " +
                                              where_ + " is busy (used by " +
                                              (who && *who ? quoted(who) : std::string("another consumer")) + ")");
      }
    }
    return make_error(ErrorCode::kIo, "leds: " + where_ + ": cannot request lines " + offsets_text() +
                                          " as outputs: " + std::strerror(err));
  }

  // "17,27,22"
  std::string offsets_text() const {
    std::string s;
    for (const LedLine& l : lines_) {
      if (!s.empty()) s += ',';
      s += std::to_string(l.offset);
    }
    return s;
  }
  // The roles line i lights: "amber", "red+amber".
  std::string role_of(std::size_t i) const {
    std::string s;
    for (std::size_t r = 0; r < kNumLedRoles; ++r) {
      if (std::find(role_lines_[r].begin(), role_lines_[r].end(), i) == role_lines_[r].end()) continue;
      if (!s.empty()) s += '+';
      s += led_role_name(kLedRoles[r]);
    }
    return s;
  }

  ChipPtr chip_;
  std::vector<LedLine> lines_;                                   // distinct lines, request order
  std::array<std::vector<std::size_t>, kNumLedRoles> role_lines_;  // indices into lines_
  std::vector<int> values_;                                      // physical values, sized once
  gpiod_line_bulk bulk_{};
  bool requested_ = false;
  std::string where_;        // "gpiochip0 [pinctrl-bcm2711]"
  std::string description_;
};

}  // namespace

Result<std::unique_ptr<StatusLeds>> make_gpiod_leds(const GpiodLedsConfig& cfg) {
  // Distinct lines (a line may light two roles: an RGB LED's amber).
  std::vector<LedLine> lines;
  std::array<std::vector<std::size_t>, kNumLedRoles> role_lines;
  for (std::size_t r = 0; r < kNumLedRoles; ++r) {
    for (const LedLine& l : cfg.lines[r]) {
      auto it = std::find_if(lines.begin(), lines.end(), [&](const LedLine& x) { return x.offset == l.offset; });
      if (it == lines.end()) it = lines.insert(lines.end(), l);
      role_lines[r].push_back(static_cast<std::size_t>(it - lines.begin()));
    }
  }
  if (lines.empty()) return make_error(ErrorCode::kInvalidArgument, "leds: no LED lines configured (led_lines)");

  auto chip = open_chip(cfg.chip);
  if (!chip) return std::move(chip).error();
  const std::string name = gpiod_chip_name(chip->get());
  const std::string label = gpiod_chip_label(chip->get());
  const unsigned int count = gpiod_chip_num_lines(chip->get());
  for (std::size_t r = 0; r < kNumLedRoles; ++r) {
    for (const LedLine& l : cfg.lines[r]) {
      if (l.offset >= count) {
        return make_error(ErrorCode::kInvalidArgument,
                          "leds: " + std::string(led_role_name(kLedRoles[r])) + " line " + std::to_string(l.offset) +
                              " is beyond " + name + " [" + label + "]'s " + std::to_string(count) + " lines (0-" +
                              std::to_string(count == 0 ? 0 : count - 1) + ")");
      }
    }
  }
  const std::string where = name + " [" + label + "]";
  const std::string description = "gpiod " + where + " " + format_led_lines(cfg.lines);
  auto leds = std::make_unique<GpiodLeds>(std::move(*chip), std::move(lines), std::move(role_lines), where, description);
  if (Status s = leds->request(cfg.consumer); !s) return std::move(s).error();
  return std::unique_ptr<StatusLeds>(std::move(leds));
}

}  // namespace fm
