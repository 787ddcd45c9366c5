add_library(fm_algo_core core.cpp)
target_link_libraries(fm_algo_core PUBLIC Eigen3::Eigen PRIVATE fm_warnings)
target_include_directories(fm_algo_core PUBLIC ${PROJECT_SOURCE_DIR})
