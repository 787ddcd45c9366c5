#include "drivers/leds/status_leds.h"

#include <utility>

#include "algo/core/assert.h"

namespace fm {
namespace {

class NoneLeds final : public StatusLeds {
 public:
  Status set(const LedLevels&, std::int64_t) override { return {}; }
  std::string describe() const override { return "none"; }
};

class LogLeds final : public StatusLeds {
 public:
  explicit LogLeds(LedLogSink sink) : sink_(std::move(sink)) {}
  Status set(const LedLevels&, std::int64_t) override { return {}; }
  void state_shown(LedState state, std::int64_t) override {
    const LedStateLook& look = led_look(state);
    sink_(std::string("leds: ") + look.name + " (" + look.meaning + ")");
  }
  std::string describe() const override { return "log"; }

 private:
  LedLogSink sink_;
};

}  // namespace

std::unique_ptr<StatusLeds> make_none_leds() { return std::make_unique<NoneLeds>(); }

std::unique_ptr<StatusLeds> make_log_leds(LedLogSink sink) {
  FM_ASSERT(sink, "make_log_leds: empty sink");
  return std::make_unique<LogLeds>(std::move(sink));
}

}  // namespace fm
