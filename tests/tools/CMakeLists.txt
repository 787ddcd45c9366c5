# The CLI end to end: real files, real exit codes. Runs the binary through the cross emulator
# when there is one (qemu-user cannot exec a foreign binary from inside another one). Their
# ctest COSTs are in tests/test_costs.cmake.
add_test(NAME cli.features COMMAND ${BASH} ${CMAKE_CURRENT_SOURCE_DIR}/cli_features_test.sh
         ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:facemorph>)
set_tests_properties(cli.features PROPERTIES LABELS tools)
add_test(NAME cli.study COMMAND ${BASH} ${CMAKE_CURRENT_SOURCE_DIR}/cli_study_test.sh
         ${PROJECT_SOURCE_DIR}/tests/algo/stats/reference ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:facemorph>)
set_tests_properties(cli.study PROPERTIES LABELS tools)
add_test(NAME cli.simulate COMMAND ${BASH} ${CMAKE_CURRENT_SOURCE_DIR}/cli_simulate_test.sh
         ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:facemorph>)
set_tests_properties(cli.simulate PROPERTIES LABELS tools)
fm_no_qemu(cli.simulate NO_QEMU "the simulator's arithmetic is checked under qemu by fm_test_sim, the recording format by fm_test_drivers and drivers.fakenect_replay")
add_test(NAME cli.calibrate COMMAND ${BASH} ${CMAKE_CURRENT_SOURCE_DIR}/cli_calibrate_test.sh
         ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:facemorph>)
set_tests_properties(cli.calibrate PROPERTIES LABELS tools)
fm_no_qemu(cli.calibrate NO_QEMU "the calibration's arithmetic runs under qemu in fm_test_calib; the CLI around it is the same code on both")
add_test(NAME cli.reconstruct COMMAND ${BASH} ${CMAKE_CURRENT_SOURCE_DIR}/cli_reconstruct_test.sh
         ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:facemorph>)
set_tests_properties(cli.reconstruct PROPERTIES LABELS tools)
add_test(NAME cli.reconstruct_handle COMMAND ${BASH} ${CMAKE_CURRENT_SOURCE_DIR}/cli_reconstruct_handle_test.sh
         ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:facemorph>)
set_tests_properties(cli.reconstruct_handle PROPERTIES LABELS tools)
add_test(NAME cli.landmarks COMMAND ${BASH} ${CMAKE_CURRENT_SOURCE_DIR}/cli_landmarks_test.sh
         ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:facemorph>)
set_tests_properties(cli.landmarks PROPERTIES LABELS tools)
fm_no_qemu(cli.landmarks NO_QEMU "the fit's arithmetic is checked under qemu by fm_test_ssm and fm_test_scan; the CLI around it is the same code on both")
add_test(NAME cli.pose COMMAND ${BASH} ${CMAKE_CURRENT_SOURCE_DIR}/cli_pose_test.sh
         ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:facemorph>)
set_tests_properties(cli.pose PROPERTIES LABELS tools)
fm_no_qemu(cli.pose NO_QEMU "the pose stage's arithmetic is checked under qemu by fm_test_pose and fm_test_scan; the CLI around it is the same code on both")
if(FM_BUILD_DAEMON)
  add_test(NAME cli.facemorphctl COMMAND ${BASH} ${CMAKE_CURRENT_SOURCE_DIR}/cli_facemorphctl_test.sh
           $<TARGET_FILE:facemorph> $<TARGET_FILE:facemorphd> $<TARGET_FILE:facemorphctl>)
  # Not beside the campaigns (tests/CMakeLists.txt): its daemon waits head_wait_s=5 for the head
  # (its worker at the loop's priority, worker_nice=0, as the e2e harness gives its daemons).
  set_tests_properties(cli.facemorphctl PROPERTIES LABELS tools RESOURCE_LOCK fm_campaign)
  fm_no_qemu(cli.facemorphctl NO_QEMU "a thin client of the protocol, which fm_test_daemon and fm_test_daemon_board run under qemu (the daemon included)")
endif()
add_test(NAME cli.record_scan COMMAND ${BASH} ${CMAKE_CURRENT_SOURCE_DIR}/cli_record_scan_test.sh $<TARGET_FILE:facemorph>)
set_tests_properties(cli.record_scan PROPERTIES LABELS tools)
fm_no_qemu(cli.record_scan NO_QEMU "three 50-frame recordings and three full scans; the format's bytes (accelerometer dumps, endianness) are checked under qemu by fm_test_drivers and drivers.fakenect_replay")
# Millimetre recordings (OpenNI2's encoding) measure as their disparity twins: two 50-frame
# simulated scans through the pipeline of `facemorph scan`.
fm_add_test(fm_test_depth_format
  SOURCES depth_format_test.cpp
  LIBS fm_tools_lib LABELS tools
  NO_QEMU "two whole scans; millimetre frames through the pipeline run on aarch64 in fm_test_scan (MillimetreFramesReconstructTheSurfaceOfDisparityFrames)")
target_compile_definitions(fm_test_depth_format PRIVATE
  FM_SHAPE_MODEL_FILE="${PROJECT_SOURCE_DIR}/data/ssm/face_model.fmssm"
  FM_FACE_MODEL_FILE="${PROJECT_SOURCE_DIR}/data/pose/head_model.fmhm")

fm_test_costs()
