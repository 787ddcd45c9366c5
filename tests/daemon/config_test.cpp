// facemorphd's configuration (daemon/config.h): the documented default file, errors that name
// the line, overrides.
#include "daemon/config.h"

#include <regex>
#include <set>

#include <gtest/gtest.h>

#include "storage/files/atomic_write.h"

namespace fm::daemon {
namespace {

TEST(Config, TheShippedFileDocumentsEveryKeyWithItsDefault) {
  auto text = read_file_limited(FM_DEFAULT_CONFIG_FILE, 1 << 20);
  ASSERT_TRUE(text.ok()) << text.error().message;
  const DaemonConfig defaults;
  std::set<std::string> documented;
  const std::regex line(R"(^#([a-z_]+) = ?(.*)$)");
  std::size_t pos = 0;
  while (pos < text->size()) {
    const std::size_t nl = text->find('\n', pos);
    const std::string l = text->substr(pos, nl - pos);
    pos = nl == std::string::npos ? text->size() : nl + 1;
    std::smatch m;
    if (!std::regex_match(l, m, line)) continue;
    documented.insert(m[1]);
    EXPECT_EQ(m[2].str(), config_value(defaults, m[1].str())) << "the file's default for " << m[1];
    // Uncommented, the documented line parses to the default.
    DaemonConfig c;
    EXPECT_TRUE(parse_config(l.substr(1), "line", c).ok()) << l;
    EXPECT_EQ(config_value(c, m[1].str()), config_value(defaults, m[1].str()));
  }
  for (const std::string& k : config_keys()) EXPECT_TRUE(documented.count(k)) << k << " is not documented in the file";
  DaemonConfig c;
  EXPECT_TRUE(parse_config(*text, "facemorphd.conf", c).ok());  // all commented: the defaults
  for (const std::string& k : config_keys()) EXPECT_EQ(config_value(c, k), config_value(defaults, k));
}

TEST(Config, ParsesSettingsAndNamesTheBadLine) {
  DaemonConfig c;
  ASSERT_TRUE(parse_config("sensor = replay:/tmp/r  # a comment\n\n  scan_frames=60\nsocket_mode = 0600\nhead_finder = roi\n",
                           "f.conf", c)
                  .ok());
  EXPECT_EQ(c.sensor, "replay:/tmp/r");
  EXPECT_EQ(c.scan_frames, 60);
  EXPECT_EQ(c.socket_mode, 0600u);
  EXPECT_EQ(c.head_finder, "roi");
  const auto err = [](std::string_view text) {
    DaemonConfig d;
    auto s = parse_config(text, "f.conf", d);
    return s.ok() ? std::string("ok") : s.error().message;
  };
  EXPECT_EQ(err("\n\nnonsense = 1\n"), "f.conf:3: unknown setting 'nonsense'");
  EXPECT_EQ(err("scan_frames\n"), "f.conf:1: expected 'key = value'");
  EXPECT_NE(err("scan_frames = 5\n").find("f.conf:1: scan_frames = '5'"), std::string::npos);
  EXPECT_NE(err("scan_frames = 12x\n"), "ok");
  EXPECT_NE(err("head_wait_s = nan\n"), "ok");
  EXPECT_NE(err("socket_mode = 0999\n"), "ok");
  EXPECT_NE(err("sensor = kinect\n"), "ok");
  EXPECT_NE(err("sensor = replay:\n"), "ok");
  EXPECT_NE(err("sensor = oni:\n"), "ok");
  EXPECT_EQ(err("sensor = oni:/tmp/a.oni\n"), "ok");
  EXPECT_EQ(err("sensor = openni2:Dummy\n"), "ok");
  EXPECT_EQ(err("sensor = auto\n"), "ok");
  EXPECT_EQ(err("sensor = auto:A00364A11700045A\n"), "ok");
  EXPECT_NE(err("geodesic = fast\n"), "ok");
  EXPECT_NE(err("state_dir =\n"), "ok");
  EXPECT_EQ(err("shape_model =\n"), "ok");  // empty = the default model
}

TEST(Config, OverridesApplyAfterTheFile) {
  DaemonConfig c;
  ASSERT_TRUE(parse_config("sensor = replay:/a\n", "f", c).ok());
  ASSERT_TRUE(apply_setting(c, "sensor", "replay:/b").ok());
  EXPECT_EQ(c.sensor, "replay:/b");
  EXPECT_FALSE(apply_setting(c, "no_such_key", "1").ok());
  EXPECT_TRUE(load_config_file("/nonexistent/facemorphd.conf", false, c).ok());   // optional: defaults
  EXPECT_FALSE(load_config_file("/nonexistent/facemorphd.conf", true, c).ok());   // --config: required
}

}  // namespace
}  // namespace fm::daemon
