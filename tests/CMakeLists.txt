include(GoogleTest)

# Test support: analytic shapes and helpers shared by every suite.
add_library(fm_test_support support/shapes.cpp)
target_link_libraries(fm_test_support PUBLIC fm_algo_mesh PRIVATE fm_warnings)

# fm_add_test(<name> SOURCES ... LIBS ... [LABELS ...])
# One executable per suite; each TEST() becomes its own ctest entry.
function(fm_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} fm_test_support GTest::gtest GTest::gtest_main fm_warnings)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "${T_LABELS}")
endfunction()

fm_add_test(fm_test_mesh
  SOURCES algo/mesh/mesh_topology_test.cpp algo/mesh/mesh_checks_test.cpp
          algo/mesh/closest_point_test.cpp algo/mesh/geodesic_distance_test.cpp
  LIBS fm_algo_mesh LABELS algo)
fm_add_test(fm_test_features
  SOURCES algo/features/sphere_section_test.cpp
          algo/features/geodesic_isoline_test.cpp algo/features/face_measurements_test.cpp
  LIBS fm_algo_features fm_sim LABELS algo)
fm_add_test(fm_test_storage_files
  SOURCES storage/ply_test.cpp storage/landmarks_json_test.cpp
  LIBS fm_storage_files LABELS storage)
fm_add_test(fm_test_sim
  SOURCES sim/simple_head_test.cpp
  LIBS fm_sim fm_algo_mesh LABELS sim)
if(FM_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(FM_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
fm_add_test(fm_test_stats
  SOURCES algo/stats/special_functions_test.cpp algo/stats/univariate_test.cpp
          algo/stats/bivariate_test.cpp algo/stats/cfa_test.cpp
  LIBS fm_algo_stats LABELS algo)
target_compile_definitions(fm_test_stats PRIVATE FM_STATS_REF_DIR="${CMAKE_CURRENT_SOURCE_DIR}/algo/stats/reference")
