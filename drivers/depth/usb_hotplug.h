// Hot-plug of the depth sensors (issue 17, section 3): libusb's hot-plug callbacks for the
// sensors' USB ids, delivered through the daemon's event loop, so that a sensor plugged in is
// opened at once instead of at the next bounded retry.
//
// The monitor has its own libusb context (libfreenect and OpenNI2 keep theirs) and opens no
// device: it only hears arrivals and departures. libusb watches the kernel's uevents on a thread
// of its own (netlink on Linux) and queues them; the callbacks run inside dispatch(), on the
// caller's thread, which calls it when one of poll_fds() is readable. The descriptors are
// libusb's and do not change while the monitor lives (it opens no device, which is when libusb
// adds descriptors). A callback only counts (no allocation, no call out); the caller decides.
//
// Which ids: kDepthSensorUsbIds, the ones systemd/60-facemorph.rules gives the facemorph group
// (a test checks that both list the same). Product 0 stands for every product of the vendor.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "algo/core/result.h"

struct libusb_context;

namespace fm {

struct UsbSensorId {
  std::uint16_t vendor = 0, product = 0;  // product 0: any product of the vendor
  const char* what = "";
};

inline constexpr std::array<UsbSensorId, 7> kDepthSensorUsbIds{{
    {0x045e, 0x02ae, "Kinect v1 camera"},
    {0x045e, 0x02b0, "Kinect v1 motor"},
    {0x045e, 0x02ad, "Kinect v1 audio"},
    {0x1d27, 0x0600, "Asus Xtion / PrimeSense"},
    {0x1d27, 0x0601, "Asus Xtion / PrimeSense"},
    {0x1d27, 0x0609, "Asus Xtion / PrimeSense"},
    {0x2bc5, 0x0000, "Orbbec"},
}};

// Whether vendor:product is one of kDepthSensorUsbIds. Pure.
bool is_depth_sensor_usb_id(std::uint16_t vendor, std::uint16_t product) noexcept;

struct UsbHotplugEvents {
  std::uint64_t arrived = 0, left = 0;   // sensor devices (kDepthSensorUsbIds) only
  std::uint16_t last_vendor = 0, last_product = 0;  // the latest of them
};

class UsbHotplug {
 public:
  // A libusb context with hot-plug callbacks for every vendor of kDepthSensorUsbIds. Errors:
  // kIo (libusb does not initialise), kUnsupported (this libusb has no hot-plug: the caller
  // keeps its bounded retry). Allocates.
  static Result<std::unique_ptr<UsbHotplug>> open();
  ~UsbHotplug();
  UsbHotplug(const UsbHotplug&) = delete;
  UsbHotplug& operator=(const UsbHotplug&) = delete;

  // libusb's descriptors to poll for reading.
  std::span<const int> poll_fds() const noexcept { return fds_; }
  // Runs libusb's pending events without waiting (the callbacks count into the pending
  // events) and returns the events since the last call. No allocation.
  UsbHotplugEvents dispatch();
  // One device event as the callback records it: counted if it is a sensor's id. Public for
  // libusb's callback and for tests (no device can be plugged in on the test machines).
  void note(std::uint16_t vendor, std::uint16_t product, bool arrived) noexcept;
  // Every event counted since open().
  const UsbHotplugEvents& total() const noexcept { return total_; }

 private:
  UsbHotplug() = default;
  libusb_context* ctx_ = nullptr;
  std::vector<int> handles_, fds_;
  UsbHotplugEvents pending_, total_;
};

}  // namespace fm
