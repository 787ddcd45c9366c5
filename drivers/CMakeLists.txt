# drivers/depth: DepthSource and its implementations (replay of fakenect recordings, OpenNI2
# devices and .oni playback; the libfreenect device comes with issue 17).
add_library(fm_drv_depth depth/fakenect_recording.cpp depth/live_frame_ring.cpp depth/openni2_source.cpp)
target_link_libraries(fm_drv_depth PUBLIC fm_algo_core PRIVATE fm_storage_files nlohmann_json::nlohmann_json fm_warnings)
target_link_libraries(fm_drv_depth PRIVATE PkgConfig::OPENNI2)  # only openni2_source.cpp includes its headers
