# Every third-party dependency is found here, once (STYLE G21). Debian 12 packages only.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(PNG REQUIRED)                      # previews (storage/files/png_image)
# SQLite: the MeasurementStore (storage/). 3.37 for STRICT tables; Debian 12 has 3.40.
find_package(SQLite3 3.37 REQUIRED)             # imported target SQLite::SQLite3
find_package(PkgConfig REQUIRED)
# libfreenect: the fakenect replay test links the real API (its fakenect build replays recordings).
pkg_check_modules(FREENECT REQUIRED IMPORTED_TARGET libfreenect)
# OpenNI2 (Debian 2.2: libopenni2-dev): Asus Xtion / PrimeSense / Orbbec depth sensors and .oni
# playback (drivers/depth/openni2_source). Its .pc file is arch-independent (/usr/share/pkgconfig)
# and says -L/usr/lib; the library itself is in the multiarch directory, which the imported
# target resolves through CMAKE_LIBRARY_ARCHITECTURE (x86_64 or aarch64, toolchain file). The
# drivers (DummyDevice, OniFile, PS1080, PSLink) are loaded at run time from OpenNI2/Drivers
# beside the library (package libopenni2-0 of the target's architecture).
pkg_check_modules(OPENNI2 REQUIRED IMPORTED_TARGET libopenni2)
# libusb (1.0.26): the sensors' hot-plug callbacks (drivers/depth/usb_hotplug), a context of its
# own beside libfreenect's (libfreenect links it too).
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET "libusb-1.0>=1.0.16")
# libgpiod: the status LEDs (drivers/leds/gpiod_leds.cpp). Debian 12 ships 1.6, whose API 2.x
# replaced entirely (line requests, settings objects): refuse a 2.x rather than fail to compile.
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET "libgpiod>=1.6")
if(GPIOD_VERSION VERSION_GREATER_EQUAL 2)
  message(FATAL_ERROR "libgpiod ${GPIOD_VERSION} found: drivers/leds uses the libgpiod 1.6 API (Debian 12's libgpiod-dev)")
endif()
if(FM_BUILD_TOOLS OR FM_BUILD_DAEMON)
  find_package(CLI11 2.1 REQUIRED)
endif()
find_package(Threads REQUIRED)                 # the daemon's scan worker
if(FM_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(FM_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
