# drivers/depth: DepthSource and its implementations: recordings (fakenect format), the Kinect
# v1 through libfreenect; OpenNI2 devices follow (issue 17).
add_library(fm_drv_depth depth/fakenect_recording.cpp depth/live_frame_ring.cpp depth/freenect_source.cpp)
target_link_libraries(fm_drv_depth PUBLIC fm_algo_core PRIVATE fm_storage_files nlohmann_json::nlohmann_json PkgConfig::FREENECT Threads::Threads fm_warnings)
