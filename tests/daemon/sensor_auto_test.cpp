// sensor=auto in-process, against the real libfreenect and OpenNI2 (no Kinect and no OpenNI2
// device plugged in: skipped otherwise). What the daemon cannot be made to see from outside: a
// device of the other kind turning up after a start with nothing plugged in. OpenNI2's
// DummyDevice is listed by enumerateDevices only once something in the process has opened it
// by its URI; this test does that after the SensorManager started with nothing, which is a
// millimetre device appearing where the scans were set up for the Kinect's disparity.
#include <gtest/gtest.h>

#include "daemon/sensor.h"
#include "drivers/depth/freenect_source.h"
#include "drivers/depth/openni2_source.h"

namespace fm::daemon {
namespace {

bool no_real_sensor() {
  auto devices = list_openni2_devices();
  return devices.ok() && devices->empty() && freenect_device_count() == 0;
}

TEST(SensorAuto, NothingPluggedInAssumesTheKinectAndRefusesAnOpenNi2DeviceThatTurnsUpLater) {
  if (!no_real_sensor()) GTEST_SKIP() << "a real Kinect or OpenNI2 device is plugged in";
  auto m = SensorManager::open("auto");
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_TRUE(m->is_auto());
  EXPECT_TRUE(m->is_live());
  EXPECT_FALSE(m->available());
  EXPECT_EQ(m->last_error(), "auto: neither libfreenect nor OpenNI2 sees a device");
  EXPECT_EQ(m->info().encoding, DepthEncoding::kKinectDisparity11);
  EXPECT_EQ(m->info().intrinsics.width, 640);
  EXPECT_EQ(m->auto_seen_total(), 0u);
  EXPECT_FALSE(m->auto_chosen().has_value());
  EXPECT_FALSE(m->try_open().ok());  // the retry enumerates again: still nothing

  {  // Open the Dummy by its URI once: from now on OpenNI2 lists it.
    OpenNi2Config oc;
    oc.uri = "Dummy";
    auto dummy = make_openni2_source(oc);
    ASSERT_TRUE(dummy.ok()) << dummy.error().message;
  }
  auto listed = list_openni2_devices();
  ASSERT_TRUE(listed.ok());
  if (listed->empty()) GTEST_SKIP() << "this OpenNI2 does not list the DummyDevice after an open";

  const Status s = m->try_open();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kUnsupported);
  EXPECT_FALSE(m->available());
  EXPECT_EQ(m->last_error(),
            "auto: found OpenNI2 Table Tennis Dummy, but the scans were set up at start for 640x480 kinect_disparity11 "
            "frames: restart facemorphd with it plugged in");
  ASSERT_EQ(m->auto_seen().size(), 1u);
  EXPECT_EQ(m->auto_seen()[0].library, SeenDevice::Library::kOpenNi2);
  EXPECT_EQ(m->auto_seen()[0].id, "Dummy");
  EXPECT_FALSE(m->auto_chosen().has_value());

  // Started now, auto takes the listed Dummy as the first OpenNI2 device, in its format.
  auto n = SensorManager::open("auto");
  ASSERT_TRUE(n.ok()) << n.error().message;
  EXPECT_TRUE(n->available()) << n->last_error();
  EXPECT_STREQ(n->library(), "OpenNI2");
  EXPECT_EQ(n->info().encoding, DepthEncoding::kMillimetres);
  EXPECT_EQ(n->info().intrinsics.width, 320);
  ASSERT_TRUE(n->auto_chosen().has_value());
  EXPECT_EQ(n->auto_chosen()->id, "Dummy");
  EXPECT_TRUE(n->auto_chosen()->listed);
}

}  // namespace
}  // namespace fm::daemon
