# The depth camera's focal lengths from a board with holes (issue 16): pure computation on Eigen.
add_library(fm_algo_calib board_calibration.cpp)
target_link_libraries(fm_algo_calib PUBLIC fm_algo_core PRIVATE fm_warnings)
