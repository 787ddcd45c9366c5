# Statistical shape model of the face (issue 7): PCA over meshes in correspondence and its fit
# to a scan. Eigen + fm_algo_mesh, and fm_algo_surface for its triangle grid (closest points).
add_library(fm_algo_ssm
  similarity.cpp
  shape_model.cpp
  fit_shape_model.cpp
  fit_trust.cpp
  nonrigid_icp.cpp)
target_link_libraries(fm_algo_ssm PUBLIC fm_algo_mesh PRIVATE fm_algo_surface fm_warnings)
fm_unity(fm_algo_ssm)
