#include "drivers/depth/usb_hotplug.h"

#include <libusb-1.0/libusb.h>
#include <poll.h>

#include <string>

namespace fm {

bool is_depth_sensor_usb_id(std::uint16_t vendor, std::uint16_t product) noexcept {
  for (const UsbSensorId& id : kDepthSensorUsbIds) {
    if (id.vendor == vendor && (id.product == 0 || id.product == product)) return true;
  }
  return false;
}

namespace {

int LIBUSB_CALL on_event(libusb_context* /*ctx*/, libusb_device* dev, libusb_hotplug_event event, void* user) {
  libusb_device_descriptor d{};
  if (libusb_get_device_descriptor(dev, &d) == 0) {
    static_cast<UsbHotplug*>(user)->note(d.idVendor, d.idProduct, event == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED);
  }
  return 0;  // stay registered
}

}  // namespace

Result<std::unique_ptr<UsbHotplug>> UsbHotplug::open() {
  std::unique_ptr<UsbHotplug> h(new UsbHotplug());
  if (const int r = libusb_init(&h->ctx_); r != 0) {
    h->ctx_ = nullptr;
    return make_error(ErrorCode::kIo, std::string("USB hot-plug: libusb does not initialise: ") + libusb_error_name(r));
  }
  if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG) == 0) {
    return make_error(ErrorCode::kUnsupported, "USB hot-plug: this libusb has no hot-plug support");
  }
  std::uint16_t registered[kDepthSensorUsbIds.size()] = {};
  std::size_t vendors = 0;
  for (const UsbSensorId& id : kDepthSensorUsbIds) {
    bool seen = false;
    for (std::size_t k = 0; k < vendors; ++k) seen = seen || registered[k] == id.vendor;
    if (seen) continue;
    registered[vendors++] = id.vendor;
    libusb_hotplug_callback_handle handle = 0;
    const int r = libusb_hotplug_register_callback(
        h->ctx_, static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED | LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
        LIBUSB_HOTPLUG_NO_FLAGS, id.vendor, LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY, &on_event, h.get(), &handle);
    if (r != LIBUSB_SUCCESS) {
      return make_error(ErrorCode::kIo, std::string("USB hot-plug: cannot register a callback: ") + libusb_error_name(r));
    }
    h->handles_.push_back(handle);
  }
  const libusb_pollfd** fds = libusb_get_pollfds(h->ctx_);
  if (fds == nullptr) return make_error(ErrorCode::kUnsupported, "USB hot-plug: libusb gives no descriptors to poll");
  for (std::size_t k = 0; fds[k] != nullptr; ++k) {
    if ((fds[k]->events & POLLIN) != 0) h->fds_.push_back(fds[k]->fd);
  }
  libusb_free_pollfds(fds);
  if (h->fds_.empty()) return make_error(ErrorCode::kUnsupported, "USB hot-plug: libusb gives no descriptors to poll");
  return h;
}

UsbHotplug::~UsbHotplug() {
  if (ctx_ == nullptr) return;
  for (int handle : handles_) libusb_hotplug_deregister_callback(ctx_, handle);
  libusb_exit(ctx_);
}

UsbHotplugEvents UsbHotplug::dispatch() {
  timeval zero{0, 0};
  (void)libusb_handle_events_timeout_completed(ctx_, &zero, nullptr);
  const UsbHotplugEvents out = pending_;
  pending_ = {};
  return out;
}

void UsbHotplug::note(std::uint16_t vendor, std::uint16_t product, bool arrived) noexcept {
  if (!is_depth_sensor_usb_id(vendor, product)) return;
  for (UsbHotplugEvents* e : {&pending_, &total_}) {
    ++(arrived ? e->arrived : e->left);
    e->last_vendor = vendor;
    e->last_product = product;
  }
}

}  // namespace fm
