add_library(fm_sim simple_head.cpp implicit_mesher.cpp foreign_head.cpp depth_renderer.cpp kinect_simulator.cpp acquisition.cpp preview.cpp head_generator.cpp scene_props.cpp calibration_board.cpp)
target_link_libraries(fm_sim PUBLIC fm_algo_mesh fm_algo_calib PRIVATE fm_warnings)
