# Fuzz targets for every parser of outside data (issue 20 section 3; README.md "Fuzzing").
# Two builds of the same sources (fuzz_target.h):
#  - FM_FUZZ=ON (clang, build/fuzz; `make fuzz`): one libFuzzer program fm_fuzz_<target> each,
#    the whole tree instrumented (-fsanitize=fuzzer-no-link,address,undefined, top CMakeLists).
#  - the normal build: fm_test_fuzz_replay, every target's body in one GoogleTest binary that
#    replays corpus/<target>/ and regressions/<target>/ (in make test, and under ASan there).
# daemon/config.cpp and tools/csv_table.cpp are compiled in here rather than linked: their
# libraries (fm_daemon_lib, fm_tools_lib) hold the whole daemon and CLI.
set(FM_FUZZ_TARGETS protocol ply pgm fakenect sidecar landmarks csv face_model shape_model config)

set(fm_fuzz_libs_protocol fm_protocol)
set(fm_fuzz_libs_ply fm_storage_files)
set(fm_fuzz_libs_pgm fm_storage_files)
set(fm_fuzz_libs_landmarks fm_storage_files)
set(fm_fuzz_libs_face_model fm_storage_files)
set(fm_fuzz_libs_shape_model fm_storage_files)
set(fm_fuzz_libs_fakenect fm_drv_depth)
set(fm_fuzz_libs_sidecar fm_drv_depth)
set(fm_fuzz_libs_csv fm_algo_core Eigen3::Eigen)
set(fm_fuzz_extra_csv ${PROJECT_SOURCE_DIR}/tools/csv_table.cpp)
set(fm_fuzz_libs_config fm_drv_leds fm_storage_files)
set(fm_fuzz_extra_config ${PROJECT_SOURCE_DIR}/daemon/config.cpp)

if(FM_FUZZ)
  add_custom_target(fm_fuzz)
  foreach(t ${FM_FUZZ_TARGETS})
    add_executable(fm_fuzz_${t} ${t}_fuzz.cpp ${fm_fuzz_extra_${t}})
    target_include_directories(fm_fuzz_${t} PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(fm_fuzz_${t} PRIVATE ${fm_fuzz_libs_${t}} nlohmann_json::nlohmann_json fm_warnings)
    target_link_options(fm_fuzz_${t} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fm_fuzz fm_fuzz_${t})
  endforeach()
  return()
endif()

set(replay_sources replay_main.cpp)
set(replay_libs)
foreach(t ${FM_FUZZ_TARGETS})
  list(APPEND replay_sources ${t}_fuzz.cpp ${fm_fuzz_extra_${t}})
  list(APPEND replay_libs ${fm_fuzz_libs_${t}})
endforeach()
list(REMOVE_DUPLICATES replay_libs)
fm_add_test(fm_test_fuzz_replay
  SOURCES ${replay_sources}
  LIBS ${replay_libs} nlohmann_json::nlohmann_json LABELS fuzz)
# A unity build like the other suites (two batches; nlohmann::json and GoogleTest compiled
# twice instead of thirteen times): each body is a static function of its own name, each
# target's helpers live in a namespace of its own (fm::fuzz_<target>).
target_include_directories(fm_test_fuzz_replay PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(fm_test_fuzz_replay PRIVATE FM_FUZZ_REPLAY=1 FM_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
