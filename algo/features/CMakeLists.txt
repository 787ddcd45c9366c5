add_library(fm_algo_features
  sphere_section.cpp
  geodesic_isoline.cpp
  face_measurements.cpp)
target_link_libraries(fm_algo_features PUBLIC fm_algo_mesh PRIVATE fm_warnings)
fm_unity(fm_algo_features)
