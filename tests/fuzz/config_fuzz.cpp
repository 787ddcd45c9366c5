// facemorphd's configuration file (daemon/config.h parse_config). Whatever it accepts can be
// written back key by key (config_value) and read again (apply_setting) to the same value.
#include "daemon/config.h"
#include "tests/fuzz/fuzz_target.h"

FM_FUZZ_TARGET(config) {
  using namespace fm;
  daemon::DaemonConfig cfg;
  const Status s = daemon::parse_config(fuzz::as_text(data, size), "fuzz.conf", cfg);
  if (!s) {
    FM_FUZZ_CHECK(fuzz::one_line(s.error().message));
    return 0;
  }
  daemon::DaemonConfig again;
  for (const std::string& key : daemon::config_keys()) {
    const std::string value = daemon::config_value(cfg, key);
    const Status set = daemon::apply_setting(again, key, value);
    FM_FUZZ_CHECK(set.ok());
    FM_FUZZ_CHECK(daemon::config_value(again, key) == value);
  }
  return 0;
}
