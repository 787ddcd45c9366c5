add_executable(fm_bench_features bench_features.cpp)
target_link_libraries(fm_bench_features PRIVATE fm_algo_features fm_sim benchmark::benchmark fm_warnings)

add_executable(fm_bench_recon bench_recon.cpp)
target_link_libraries(fm_bench_recon PRIVATE fm_algo_recon fm_algo_surface fm_sim benchmark::benchmark fm_warnings)

add_executable(fm_bench_landmarks bench_landmarks.cpp)
target_link_libraries(fm_bench_landmarks PRIVATE fm_algo_ssm fm_storage_files fm_sim benchmark::benchmark fm_warnings)
target_compile_definitions(fm_bench_landmarks PRIVATE FM_SHAPE_MODEL_FILE="${PROJECT_SOURCE_DIR}/data/ssm/face_model.fmssm")

add_executable(fm_bench_pose bench_pose.cpp)
target_link_libraries(fm_bench_pose PRIVATE fm_algo_pose fm_storage_files fm_sim benchmark::benchmark fm_warnings)
target_compile_definitions(fm_bench_pose PRIVATE FM_FACE_MODEL_FILE="${PROJECT_SOURCE_DIR}/data/pose/head_model.fmhm")

# The daemon's memory and latency over many scans (issue 15): a plain program, not Google Benchmark.
if(FM_BUILD_DAEMON AND FM_BUILD_TOOLS)
  # The tests' daemon harness, compiled once for both (benchmarks are built on the host only,
  # where the harness has no emulator).
  add_executable(fm_bench_daemon bench_daemon.cpp)
  target_link_libraries(fm_bench_daemon PRIVATE fm_test_daemon_harness fm_tools_lib fm_drv_depth
                        nlohmann_json::nlohmann_json fm_warnings)
  target_compile_definitions(fm_bench_daemon PRIVATE
    FM_SHAPE_MODEL_FILE="${PROJECT_SOURCE_DIR}/data/ssm/face_model.fmssm"
    FM_FACE_MODEL_FILE="${PROJECT_SOURCE_DIR}/data/pose/head_model.fmhm")
  target_include_directories(fm_bench_daemon PRIVATE ${PROJECT_SOURCE_DIR}/tests)
endif()

# Instructions per stage of a whole scan under callgrind (issue 19; tools/bench/instructions.sh).
# callgrind.h comes with Debian's valgrind package; without it this program is not built.
find_path(FM_CALLGRIND_INCLUDE valgrind/callgrind.h)
if(FM_CALLGRIND_INCLUDE)
  add_executable(fm_bench_instructions bench_instructions.cpp)
  target_include_directories(fm_bench_instructions SYSTEM PRIVATE ${FM_CALLGRIND_INCLUDE})
  target_link_libraries(fm_bench_instructions PRIVATE fm_scan fm_storage_files fm_sim fm_warnings)
  target_compile_definitions(fm_bench_instructions PRIVATE
    FM_SHAPE_MODEL_FILE="${PROJECT_SOURCE_DIR}/data/ssm/face_model.fmssm"
    FM_FACE_MODEL_FILE="${PROJECT_SOURCE_DIR}/data/pose/head_model.fmhm")
else()
  message(STATUS "valgrind/callgrind.h not found: fm_bench_instructions not built (apt-get install valgrind)")
endif()
