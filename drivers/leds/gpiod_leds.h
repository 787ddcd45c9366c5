// The status LEDs on GPIO lines through libgpiod 1.6 (Debian 12; the C API: its C++ bindings
// throw for every failure, the C API's -1/errno maps straight to Result). One request for all
// the board's lines, as outputs, consumer "facemorphd", held for the object's life; set() is
// one gpiod_line_set_value_bulk(). The request starts with every LED dark; the destructor
// drives them dark again, then releases the lines and closes the chip (a crash leaves them as
// they were: the kernel releases the request, the pins keep their last level).
//
// Active-low per line is applied here, in software: the v1 uAPI that libgpiod 1.6 speaks
// takes one set of flags for a whole request, so mixed active-high and active-low lines
// would need two requests; inverting the level per line keeps one.
#pragma once

#include <memory>
#include <string>

#include "algo/core/result.h"
#include "drivers/leds/led_config.h"
#include "drivers/leds/status_leds.h"

namespace fm {

struct GpiodLedsConfig {
  // "/dev/gpiochip0" (a path), "gpiochip0" (a name), "0" (a number) or a label
  // ("pinctrl-bcm2711"), as led_chip says.
  std::string chip = "gpiochip0";
  LedLines lines = default_led_lines();  // at least one line (parse_led_lines checks the rest)
  std::string consumer = "facemorphd";
};

// Opens the chip and requests the lines. Errors, one line each, naming the chip and line:
//   kNotFound         no such chip (path, name, number or label), listing the chips there are
//                     ("this machine has no GPIO chip" when /dev has none)
//   kInvalidArgument  not a GPIO chip (e.g. /dev/null), a line beyond the chip's lines, no lines
//   kIo               permission denied, a line busy (with its consumer), any other failure
Result<std::unique_ptr<StatusLeds>> make_gpiod_leds(const GpiodLedsConfig& cfg);

}  // namespace fm
