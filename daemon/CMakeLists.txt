# daemon/: facemorphd (issue 15). fm_protocol (the socket protocol) is shared with the client,
# facemorphctl (tools/); fm_daemon_lib holds the rest so that the tests drive the real Service.
add_library(fm_protocol protocol.cpp)
target_include_directories(fm_protocol PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(fm_protocol PUBLIC fm_algo_core nlohmann_json::nlohmann_json PRIVATE fm_warnings)

add_library(fm_daemon_lib STATIC config.cpp event_loop.cpp log.cpp sd_notify.cpp sensor.cpp service.cpp worker.cpp)
fm_unity(fm_daemon_lib)
target_link_libraries(fm_daemon_lib
  PUBLIC fm_protocol fm_scan fm_storage fm_drv_depth fm_drv_leds Threads::Threads
  PRIVATE fm_storage_files fm_warnings)

add_executable(facemorphd main.cpp)
target_link_libraries(facemorphd PRIVATE fm_daemon_lib fm_storage_files CLI11::CLI11 fm_warnings)
target_compile_definitions(facemorphd PRIVATE FM_VERSION="${PROJECT_VERSION}")
install(TARGETS facemorphd RUNTIME DESTINATION sbin)

# The models next to the binary, as for the CLI (scan/model_files.h looks there first).
foreach(model ${PROJECT_SOURCE_DIR}/data/ssm/face_model.fmssm ${PROJECT_SOURCE_DIR}/data/pose/head_model.fmhm)
  if(EXISTS ${model})
    get_filename_component(name ${model} NAME)
    configure_file(${model} ${CMAKE_CURRENT_BINARY_DIR}/${name} COPYONLY)
  endif()
endforeach()
