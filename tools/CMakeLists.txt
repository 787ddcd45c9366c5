# The offline CLI. Commands live in cmd_*.cpp; main.cpp only wires CLI11 to them.
add_library(fm_tools_lib STATIC cmd_features.cpp cmd_demo.cpp measurement_report.cpp
  cmd_study.cpp csv_table.cpp study_report.cpp
  cmd_simulate.cpp cmd_head.cpp head_options.cpp cmd_reconstruct.cpp cmd_compare.cpp pipeline_steps.cpp
  cmd_ssm.cpp cmd_scan.cpp cmd_landmark_study.cpp cmd_pose.cpp pose_steps.cpp cmd_pose_model.cpp cmd_calibrate.cpp)
target_include_directories(fm_tools_lib PUBLIC ${PROJECT_SOURCE_DIR})
fm_unity(fm_tools_lib BATCH 32)
target_link_libraries(fm_tools_lib
  PUBLIC fm_scan fm_algo_features fm_algo_stats fm_storage_files fm_sim fm_drv_depth fm_algo_recon fm_algo_surface fm_algo_ssm fm_algo_pose fm_algo_calib nlohmann_json::nlohmann_json CLI11::CLI11
  PRIVATE fm_warnings)

add_executable(facemorph main.cpp)
target_link_libraries(facemorph PRIVATE fm_tools_lib fm_warnings)
install(TARGETS facemorph RUNTIME DESTINATION bin)

# The daemon's client (issue 15): the socket protocol only, no algorithm.
if(FM_BUILD_DAEMON)
  add_executable(facemorphctl facemorphctl.cpp)
  target_link_libraries(facemorphctl PRIVATE fm_protocol CLI11::CLI11 fm_warnings)
  install(TARGETS facemorphctl RUNTIME DESTINATION bin)
endif()

# The face shape model (issue 7), built by `facemorph ssm-build` (data/ssm/README.md) and
# committed; the CLI finds it next to its binary, or in share/facemorph when installed.
set(FM_SHAPE_MODEL ${PROJECT_SOURCE_DIR}/data/ssm/face_model.fmssm)
if(EXISTS ${FM_SHAPE_MODEL})
  configure_file(${FM_SHAPE_MODEL} ${CMAKE_CURRENT_BINARY_DIR}/face_model.fmssm COPYONLY)
  install(FILES ${FM_SHAPE_MODEL} DESTINATION share/facemorph)
endif()

# The generic face model of the pose stage (issue 6), built by `facemorph pose-model-build`
# (data/pose/README.md) and committed; found like the shape model.
set(FM_POSE_MODEL ${PROJECT_SOURCE_DIR}/data/pose/head_model.fmhm)
if(EXISTS ${FM_POSE_MODEL})
  configure_file(${FM_POSE_MODEL} ${CMAKE_CURRENT_BINARY_DIR}/head_model.fmhm COPYONLY)
  install(FILES ${FM_POSE_MODEL} DESTINATION share/facemorph)
endif()
