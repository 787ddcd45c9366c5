# drivers/depth: DepthSource and its implementations (replay of fakenect recordings now; the
# libfreenect and OpenNI2 devices come with the daemon issue).
add_library(fm_drv_depth depth/fakenect_recording.cpp depth/live_frame_ring.cpp)
target_link_libraries(fm_drv_depth PUBLIC fm_algo_core PRIVATE fm_storage_files nlohmann_json::nlohmann_json fm_warnings)
