# Surface reconstruction (issue 5): screened Poisson, trimming to the observed region, and the
# surface comparison core. Eigen + fm_algo_mesh only (STYLE G1, G4).
add_library(fm_algo_surface
  point_grid.cpp
  marching_tetrahedra.cpp
  poisson_reconstructor.cpp
  trim_to_observed.cpp
  smooth_mesh.cpp
  triangle_grid.cpp
  compare_surfaces.cpp)
target_link_libraries(fm_algo_surface PUBLIC fm_algo_mesh PRIVATE fm_warnings)
fm_unity(fm_algo_surface)
