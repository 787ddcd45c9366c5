// sensor=auto's choice among the devices both libraries list (daemon/sensor.h,
// auto_candidates): the preferred serial or URI first, then the Kinects, then the OpenNI2
// devices, each in its library's order. Pure: the enumeration itself runs against the real
// libraries in the e2e suite (libfreenect's fakenect build, OpenNI2's DummyDevice).
#include <gtest/gtest.h>

#include "daemon/sensor.h"

namespace fm::daemon {
namespace {

using Lib = SeenDevice::Library;

SeenDevice kinect(int index, std::string serial) {
  SeenDevice d;
  d.library = Lib::kFreenect;
  d.model = "Kinect v1";
  d.id = std::move(serial);
  d.index = index;
  return d;
}
SeenDevice xtion(std::string uri) {
  SeenDevice d;
  d.library = Lib::kOpenNi2;
  d.model = "PrimeSense PS1080";
  d.id = std::move(uri);
  d.usb_vendor_id = 0x1d27;
  d.usb_product_id = 0x0601;
  return d;
}

std::vector<std::string> ids(const std::vector<SeenDevice>& v) {
  std::vector<std::string> out;
  for (const SeenDevice& d : v) out.push_back(std::string(library_name(d.library)) + ":" + d.id + (d.listed ? "" : "?"));
  return out;
}

TEST(SensorAuto, KinectsBeforeOpenNi2DevicesEachInTheirLibrarysOrder) {
  // Listed as enumerate() lists them: libfreenect's, then OpenNI2's; the order holds even if not.
  const std::vector<SeenDevice> seen{xtion("1d27/0601@1/4"), kinect(0, "A1"), xtion("1d27/0601@2/3"), kinect(1, "B2")};
  EXPECT_EQ(ids(auto_candidates(seen, "")),
            (std::vector<std::string>{"libfreenect:A1", "libfreenect:B2", "OpenNI2:1d27/0601@1/4", "OpenNI2:1d27/0601@2/3"}));
  EXPECT_TRUE(auto_candidates({}, "").empty());
}

TEST(SensorAuto, ThePreferredSerialOrUriComesFirst) {
  const std::vector<SeenDevice> seen{kinect(0, "A1"), kinect(1, "B2"), xtion("1d27/0601@1/4")};
  EXPECT_EQ(ids(auto_candidates(seen, "B2")),
            (std::vector<std::string>{"libfreenect:B2", "libfreenect:A1", "OpenNI2:1d27/0601@1/4"}));
  EXPECT_EQ(ids(auto_candidates(seen, "1d27/0601@1/4")),
            (std::vector<std::string>{"OpenNI2:1d27/0601@1/4", "libfreenect:A1", "libfreenect:B2"}));
}

TEST(SensorAuto, APreferredIdNoLibraryListsIsTriedAsAnOpenNi2UriFirstThenTheRest) {
  // OpenNI2 opens some devices by URI only (its DummyDevice "Dummy"); an absent serial falls
  // back to the usual order after that one try.
  const std::vector<SeenDevice> seen{kinect(0, ""), xtion("1d27/0601@1/4")};
  const auto c = auto_candidates(seen, "Dummy");
  EXPECT_EQ(ids(c), (std::vector<std::string>{"OpenNI2:Dummy?", "libfreenect:", "OpenNI2:1d27/0601@1/4"}));
  EXPECT_FALSE(c[0].listed);
  EXPECT_EQ(c[1].index, 0);
  EXPECT_EQ(ids(auto_candidates({}, "Dummy")), (std::vector<std::string>{"OpenNI2:Dummy?"}));
}

TEST(SensorAuto, AKinectWithoutASerialIsNeverThePreferredOne) {
  // fakenect's Kinect has no serial: an empty id matches no preference.
  const std::vector<SeenDevice> seen{kinect(0, ""), kinect(1, "B2")};
  EXPECT_EQ(ids(auto_candidates(seen, "B2")), (std::vector<std::string>{"libfreenect:B2", "libfreenect:"}));
}

}  // namespace
}  // namespace fm::daemon
