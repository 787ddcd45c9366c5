// The sensors' USB hot-plug monitor (drivers/depth/usb_hotplug.h) on the real libusb. No USB
// device can be plugged in on the test machines (no USB bus, no gadget module, and libusb
// takes hot-plug uevents from the kernel only), so libusb's callback is exercised through the
// function it calls (note); the rest is libusb's own: a context with the callbacks registered
// and its descriptors, dispatched without waiting.
#include <algorithm>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "drivers/depth/usb_hotplug.h"

namespace fm {
namespace usb_hotplug_test {  // this file's own names (test executables are unity builds)
namespace {

TEST(UsbHotplug, KnowsTheSensorsIdsAndNothingElse) {
  EXPECT_TRUE(is_depth_sensor_usb_id(0x045e, 0x02ae));  // Kinect v1 camera
  EXPECT_TRUE(is_depth_sensor_usb_id(0x045e, 0x02b0));  // its motor
  EXPECT_FALSE(is_depth_sensor_usb_id(0x045e, 0x0040));  // a Microsoft mouse
  EXPECT_TRUE(is_depth_sensor_usb_id(0x1d27, 0x0601));  // Xtion
  EXPECT_FALSE(is_depth_sensor_usb_id(0x1d27, 0x0602));
  EXPECT_TRUE(is_depth_sensor_usb_id(0x2bc5, 0x0401));  // any Orbbec
  EXPECT_FALSE(is_depth_sensor_usb_id(0x0000, 0x0000));
}

// The ids the monitor listens for are the ones the udev rules give the facemorph group: a sensor
// the daemon may open is one it hears arrive, and the other way round.
TEST(UsbHotplug, ListensForTheIdsOfTheUdevRules) {
  std::ifstream in(FM_UDEV_RULES_FILE);
  ASSERT_TRUE(in.good()) << FM_UDEV_RULES_FILE;
  std::set<std::pair<int, int>> rules, table;
  const std::regex vendor(R"re(ATTR\{idVendor\}=="([0-9a-f]{4})")re"), product(R"re(ATTR\{idProduct\}=="([0-9a-f|]+)")re");
  std::string line;
  while (std::getline(in, line)) {
    std::smatch v, p;
    if (line.starts_with("#") || !std::regex_search(line, v, vendor)) continue;
    const int vid = std::stoi(v[1].str(), nullptr, 16);
    if (!std::regex_search(line, p, product)) {
      rules.insert({vid, 0});
      continue;
    }
    std::stringstream ids(p[1].str());
    for (std::string id; std::getline(ids, id, '|');) rules.insert({vid, std::stoi(id, nullptr, 16)});
  }
  for (const UsbSensorId& id : kDepthSensorUsbIds) table.insert({id.vendor, id.product});
  EXPECT_EQ(rules, table);
  EXPECT_EQ(table.size(), kDepthSensorUsbIds.size());
}

TEST(UsbHotplug, OpensLibusbAndCountsOnlyTheSensorsEvents) {
  auto h = UsbHotplug::open();
  ASSERT_TRUE(h.ok()) << h.error().message;  // libusb 1.0.26 on Linux has hot-plug (netlink)
  UsbHotplug& m = **h;
  EXPECT_FALSE(m.poll_fds().empty());
  UsbHotplugEvents e = m.dispatch();  // nothing plugged in: nothing happened
  EXPECT_EQ(e.arrived, 0u);
  EXPECT_EQ(e.left, 0u);
  m.note(0x045e, 0x02ae, true);
  m.note(0x046d, 0xc52b, true);  // a receiver for a keyboard: not a sensor
  m.note(0x2bc5, 0x0401, false);
  e = m.dispatch();
  EXPECT_EQ(e.arrived, 1u);
  EXPECT_EQ(e.left, 1u);
  EXPECT_EQ(e.last_vendor, 0x2bc5);
  EXPECT_EQ(e.last_product, 0x0401);
  e = m.dispatch();  // handed over once
  EXPECT_EQ(e.arrived + e.left, 0u);
  m.note(0x1d27, 0x0600, true);
  EXPECT_EQ(m.dispatch().arrived, 1u);
  EXPECT_EQ(m.total().arrived, 2u);
  EXPECT_EQ(m.total().left, 1u);
}

TEST(UsbHotplug, TwoMonitorsLiveSideBySide) {  // e.g. a daemon restarted in-process by a test
  auto a = UsbHotplug::open();
  auto b = UsbHotplug::open();
  ASSERT_TRUE(a.ok() && b.ok());
  (*a)->note(0x045e, 0x02ae, true);
  EXPECT_EQ((*b)->dispatch().arrived, 0u);
  EXPECT_EQ((*a)->dispatch().arrived, 1u);
}

}  // namespace
}  // namespace usb_hotplug_test
}  // namespace fm
