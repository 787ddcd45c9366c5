# The offline CLI. Commands live in cmd_*.cpp; main.cpp only wires CLI11 to them.
add_library(fm_tools_lib STATIC cmd_features.cpp cmd_demo.cpp measurement_report.cpp
  cmd_study.cpp csv_table.cpp study_report.cpp
  cmd_simulate.cpp cmd_head.cpp head_options.cpp cmd_reconstruct.cpp cmd_compare.cpp pipeline_steps.cpp)
target_include_directories(fm_tools_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(fm_tools_lib
  PUBLIC fm_algo_features fm_algo_stats fm_storage_files fm_sim fm_drv_depth fm_algo_recon fm_algo_surface nlohmann_json::nlohmann_json CLI11::CLI11
  PRIVATE fm_warnings)

add_executable(facemorph main.cpp)
target_link_libraries(facemorph PRIVATE fm_tools_lib fm_warnings)
