cmake_minimum_required(VERSION 3.25)
project(facemorph VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(FM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FM_BUILD_TESTS "Build the test suites" ON)
option(FM_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(FM_BUILD_TOOLS "Build the facemorph CLI and facemorphctl" ON)
option(FM_BUILD_DAEMON "Build facemorphd" ON)
# libFuzzer targets (tests/fuzz) in place of the test suites; clang only (`make fuzz`: CC=clang
# CXX=clang++, build/fuzz, with FM_BUILD_TESTS, FM_BUILD_TOOLS and FM_BUILD_BENCHMARKS off).
option(FM_FUZZ "Build the libFuzzer targets of tests/fuzz (clang)" OFF)
option(FM_UNITY_BUILD "Compile the CLI, the daemon's library, the algorithm libraries and the test suites as unity builds" ON)

# Unity builds where the translation units share heavy headers and instantiate the same
# templates (nlohmann::json, CLI11, GoogleTest, Eigen): compiled once per batch instead of once
# per file. Measured on fm_tools_lib's 18 files: 52 s of CPU as one unit against about 270 s as
# 18 (issue 19, section 3). The algorithm libraries of more than one file too (features, mesh,
# pose, recon, ssm, surface): each unit parses Eigen and the standard headers again, about 1.2 s
# at -O2; their 33 files took 118 s of CPU one by one and 78 s in batches (2026-12-24, host
# build). algo/stats, sim/, storage/ and drivers/ stay one object per file (their files' helpers
# share names). A file's helpers live in an anonymous namespace inside a namespace of its own,
# so that batches do not collide. -DFM_UNITY_BUILD=OFF while editing: one object per file.
function(fm_unity target)
  cmake_parse_arguments(U "" "BATCH" "" ${ARGN})
  if(NOT U_BATCH)
    set(U_BATCH 8)
  endif()
  if(FM_UNITY_BUILD)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${U_BATCH})
  endif()
endfunction()

# Strict warnings on our own targets only (vendor headers come in as SYSTEM).
add_library(fm_warnings INTERFACE)
# -Wno-maybe-uninitialized: g++ 12 reports false positives inside Eigen's inlined SSE/NEON
# packet code (the reported objects are fully assigned Vector3d temporaries).
# The fuzz build (clang) keeps the warnings but not -Werror: the tree is kept clean for g++ 12,
# whose warnings differ from clang's.
target_compile_options(fm_warnings INTERFACE -Wall -Wextra -Wpedantic -Wconversion -Wshadow
                                             $<IF:$<BOOL:${FM_FUZZ}>,-Wno-error,-Werror>
                                             $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)

# Under the sanitizers, UBSan's null and alignment checks are off by default and back on for
# the code that handles bytes from outside (fm_cold_targets below: formats, store, protocol,
# sockets, drivers, the CLI), where a pointer can be misaligned or null. The numeric code
# (algo/, sim/, scan/, the suites that build meshes and heads) reaches memory only through
# std::vector and Eigen and casts no byte buffer to a type (algo/'s two reinterpret_casts: a
# VectorXd seen as Vec3s, an address for madvise), and ASan reports a null dereference there
# itself (SEGV). On it the two checks, put on every reference Eigen's expression templates bind,
# made algo/recon/icp.cpp's object 1.38 MB instead of 0.30 MB, kept Eigen's small products out
# of line (an ASan scan tracked at 173 ms a frame, 2.8 ms without sanitizers), and doubled the
# compile (fit_shape_model.cpp 56 s -> 26 s). Measured 2026-12-24: the ASan build 1154 -> 1013 s
# of CPU, its tests 1223 -> 824 s, every test passing.
if(FM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=alignment,null -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

if(FM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FM_FUZZ needs clang (libFuzzer): CC=clang CXX=clang++")
  endif()
  if(FM_BUILD_TESTS OR FM_SANITIZE)
    message(FATAL_ERROR "FM_FUZZ is a build of its own: -DFM_BUILD_TESTS=OFF, FM_SANITIZE off")
  endif()
  # Coverage for the fuzzer in every library a target links, ASan and UBSan everywhere.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

include(toolchain/deps.cmake)

add_subdirectory(algo)
add_subdirectory(storage)
add_subdirectory(drivers)
add_subdirectory(sim)
add_subdirectory(scan)
if(FM_BUILD_DAEMON)
  add_subdirectory(daemon)
  add_subdirectory(systemd)
endif()
if(FM_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
add_subdirectory(docs/man)
if(FM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# The sanitizer build compiles at -O2 (Makefile, ASAN_OPT): the suites' meshes, heads and scans
# run 5-10x slower at -O0. Where the tests spend little time (the glue around the algorithms:
# the store, the protocol, the daemon, the drivers, the LEDs, the CLI, statistics, and the
# suites that drive them rather than compute), -O1 compiles about a third faster under ASan
# for the same checks: ASan and UBSan instrument every access and operation at -O1 as at -O2.
# algo/ (but stats), sim/ and scan/ stay at -O2. (The suites' own code compiles at -O1 in every
# build, tests/CMakeLists.txt fm_test_code; the test targets are listed here for UBSan's checks.)
# Measured 2026-12-23 (machine loaded): these 59 units 553 s of CPU instead of 859 s
# (algo/stats/cfa_fit.cpp 34 s instead of 50 s), the whole ASan build 1462 s of CPU at -O2.
# The same targets take UBSan's null and alignment checks back (see the top of this file).
if(FM_SANITIZE)
  set(fm_cold_targets fm_algo_stats fm_storage fm_storage_files fm_protocol fm_daemon_lib facemorphd
      fm_drv_depth fm_drv_leds fm_tools_lib facemorph facemorphctl
      fm_test_stats fm_test_store fm_test_storage_files fm_test_drivers fm_test_openni2 fm_test_oni
      fm_test_leds fm_test_leds_gpio_sim fm_test_daemon fm_test_sensor_auto fm_test_daemon_harness
      fm_test_daemon_e2e fm_kill_campaign fm_load_campaign fm_test_depth_format fm_test_fuzz_replay)
  foreach(t IN LISTS fm_cold_targets)
    if(TARGET ${t})
      target_compile_options(${t} PRIVATE -O1 -fsanitize=alignment,null)
    endif()
  endforeach()
endif()
