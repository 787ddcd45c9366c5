# Cross toolchain for the board (STYLE G21): Debian 12's aarch64-linux-gnu cross compiler
# (g++-aarch64-linux-gnu) against Debian's arm64 libraries installed through multiarch
# (`dpkg --add-architecture arm64`, then `apt-get install libfoo-dev:arm64`).
#
#   cmake -S . -B build/board -DCMAKE_TOOLCHAIN_FILE=toolchain/aarch64-linux-gnu.cmake
#   (or: cmake --preset board-release; or: make cross-test)
#
# There is no sysroot: the target's libraries live next to the host's, in the multiarch
# directories /usr/lib/aarch64-linux-gnu (and .../cmake, .../pkgconfig); arch-independent
# packages (Eigen3, nlohmann_json, CLI11: /usr/include, /usr/share/cmake) serve both.
# Cross-built tests run under qemu-aarch64 (package qemu-user) through
# CMAKE_CROSSCOMPILING_EMULATOR, which ctest and gtest_discover_tests both use.
# See toolchain/README.md.

set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

set(FM_CROSS_TRIPLE aarch64-linux-gnu)
set(CMAKE_C_COMPILER ${FM_CROSS_TRIPLE}-gcc)
set(CMAKE_CXX_COMPILER ${FM_CROSS_TRIPLE}-g++)
set(CMAKE_LIBRARY_ARCHITECTURE ${FM_CROSS_TRIPLE})

# Board CPU: Raspberry Pi 4 class by default (Pi 5: cortex-a76). Empty means generic armv8-a.
# The flag is baked into CMAKE_<LANG>_FLAGS on the first configure of a build dir:
# to change it later, reconfigure with `cmake --fresh -DFM_BOARD_CPU=...`.
set(FM_BOARD_CPU "cortex-a72" CACHE STRING "Board CPU passed as -mcpu= (empty: none)")
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES FM_BOARD_CPU)
if(FM_BOARD_CPU)
  set(CMAKE_C_FLAGS_INIT "-mcpu=${FM_BOARD_CPU}")
  set(CMAKE_CXX_FLAGS_INIT "-mcpu=${FM_BOARD_CPU}")
endif()

# Where find_* look. With CMAKE_LIBRARY_ARCHITECTURE set, find_library searches
# <prefix>/lib/aarch64-linux-gnu and find_package <prefix>/lib/aarch64-linux-gnu/cmake
# (plus the arch-independent <prefix>/share/cmake and <prefix>/lib/cmake), never the host's
# /usr/lib/x86_64-linux-gnu: a missing :arm64 -dev package fails at configure time
# (e.g. find_package(benchmark) with only libbenchmark-dev:amd64 installed) rather than
# linking an x86 library. No CMAKE_SYSROOT/CMAKE_FIND_ROOT_PATH: re-rooting the search
# would hide the multiarch dirs, so the LIBRARY/INCLUDE/PACKAGE modes search /usr as is.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)   # build tools (qemu, pkg-config) are host programs
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)

# pkg-config (pkg_check_modules, e.g. libfreenect in deps.cmake): the arm64 .pc files only.
set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/${FM_CROSS_TRIPLE}/pkgconfig:/usr/share/pkgconfig")
unset(ENV{PKG_CONFIG_PATH})

# Run target binaries (tests, gtest discovery) under user-mode qemu with the cross libc as
# the dynamic loader's root. Debian 12 ships /usr/bin/qemu-aarch64 in qemu-user
# (qemu-user-static's qemu-aarch64-static works too). qemu emulates the board's CPU when it
# models it (cortex-a72 yes), so an instruction the board lacks traps in the tests as it would
# on the board; otherwise qemu's default "max" CPU, which runs any armv8 -mcpu.
find_program(FM_QEMU_AARCH64 NAMES qemu-aarch64 qemu-aarch64-static)
if(FM_QEMU_AARCH64)
  # -L makes the guest's loader the cross one (/usr/aarch64-linux-gnu/lib/ld-linux-aarch64.so.1,
  # libc6-arm64-cross), but its default search path then finds libc.so.6 in the multiarch
  # /lib/aarch64-linux-gnu first (libc6:arm64, which the :arm64 -dev packages pull in, a newer
  # Debian update of 2.36). That mixed ld.so/libc pair hangs in the first pthread_create (any test
  # that starts a thread spins forever; single-threaded tests do not notice). LD_LIBRARY_PATH makes
  # libc, libstdc++ and libgcc come from the cross set, matching its loader; the other arm64
  # libraries (sqlite3, png, freenect, gtest) are still found in the multiarch directories.
  set(CMAKE_CROSSCOMPILING_EMULATOR
      "${FM_QEMU_AARCH64};-L;/usr/${FM_CROSS_TRIPLE};-E;LD_LIBRARY_PATH=/usr/${FM_CROSS_TRIPLE}/lib")
  if(FM_BOARD_CPU)
    execute_process(COMMAND "${FM_QEMU_AARCH64}" -cpu help
                    OUTPUT_VARIABLE _fm_qemu_cpus ERROR_QUIET)   # lists the models, exits 1
    string(REGEX MATCHALL "[^ \t\r\n]+" _fm_qemu_cpus "${_fm_qemu_cpus}")
    if(FM_BOARD_CPU IN_LIST _fm_qemu_cpus)
      list(APPEND CMAKE_CROSSCOMPILING_EMULATOR -cpu ${FM_BOARD_CPU})
    endif()
    unset(_fm_qemu_cpus)
  endif()
else()
  message(WARNING "qemu-aarch64 not found (apt-get install qemu-user): cross-built tests cannot run here")
endif()
