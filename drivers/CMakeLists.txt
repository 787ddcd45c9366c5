# drivers/depth: DepthSource and its implementations: recordings (fakenect format), the Kinect
# v1 through libfreenect, OpenNI2 devices (Asus Xtion, PrimeSense, Orbbec) and .oni playback.
add_library(fm_drv_depth depth/fakenect_recording.cpp depth/live_frame_ring.cpp depth/freenect_source.cpp
                         depth/openni2_source.cpp depth/usb_hotplug.cpp)
target_link_libraries(fm_drv_depth PUBLIC fm_algo_core nlohmann_json::nlohmann_json PRIVATE fm_storage_files PkgConfig::FREENECT Threads::Threads fm_warnings)  # nlohmann: intrinsics_to_json in the header
target_link_libraries(fm_drv_depth PRIVATE PkgConfig::OPENNI2)  # only openni2_source.cpp includes its headers
target_link_libraries(fm_drv_depth PRIVATE PkgConfig::LIBUSB)   # usb_hotplug.cpp: the sensors' hot-plug

# drivers/leds: StatusLeds (the hardware's small interface), the pure LedController and state
# table, and the gpiod (libgpiod 1.6), log, none and fake implementations (issue 17 section 4).
add_library(fm_drv_leds leds/led_pattern.cpp leds/led_table.cpp leds/led_controller.cpp leds/status_leds.cpp
                        leds/fake_leds.cpp leds/led_config.cpp leds/gpiod_leds.cpp leds/capture_hint.cpp)
target_link_libraries(fm_drv_leds PUBLIC fm_algo_core PRIVATE PkgConfig::GPIOD fm_warnings)
