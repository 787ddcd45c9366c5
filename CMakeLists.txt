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
option(FM_UNITY_BUILD "Compile the CLI, the daemon's library and the test suites as unity builds" ON)

# Unity builds where the translation units share heavy headers and instantiate the same
# templates (nlohmann::json, CLI11, GoogleTest, Eigen): compiled once per batch instead of once
# per file. Measured on fm_tools_lib's 18 files: 52 s of CPU as one unit against about 270 s as
# 18 (issue 19, section 3). The algorithm libraries stay one object per file: their units are
# dominated by their own code, and a change to one recompiles only it. A file's helpers live in
# an anonymous namespace inside a namespace of its own, so that batches do not collide.
function(fm_unity target)
  if(FM_UNITY_BUILD)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
  endif()
endfunction()

# Strict warnings on our own targets only (vendor headers come in as SYSTEM).
add_library(fm_warnings INTERFACE)
# -Wno-maybe-uninitialized: g++ 12 reports false positives inside Eigen's inlined SSE/NEON
# packet code (the reported objects are fully assigned Vector3d temporaries).
target_compile_options(fm_warnings INTERFACE -Wall -Wextra -Wpedantic -Wconversion -Wshadow -Werror
                                             -Wno-maybe-uninitialized)

if(FM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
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
