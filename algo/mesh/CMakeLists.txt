add_library(fm_algo_mesh
  tri_mesh.cpp
  mesh_topology.cpp
  mesh_checks.cpp
  closest_point.cpp
  geodesic_distance.cpp
  surface_apex.cpp)
target_link_libraries(fm_algo_mesh PUBLIC fm_algo_core PRIVATE fm_warnings)
fm_unity(fm_algo_mesh)
