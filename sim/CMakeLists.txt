add_library(fm_sim simple_head.cpp)
target_link_libraries(fm_sim PUBLIC fm_algo_mesh PRIVATE fm_warnings)
