# Reconstruction core (issue 5, front half): preprocessing, head ROI stand-in, TSDF fusion,
# raycasting, projective ICP and the per-frame Reconstructor. Float for fusion (STYLE G22).
add_library(fm_algo_recon
  preprocess.cpp
  head_roi.cpp
  tsdf_volume.cpp
  raycast.cpp
  icp.cpp
  surface_points.cpp
  reconstructor.cpp)
target_link_libraries(fm_algo_recon PUBLIC fm_algo_core PRIVATE fm_warnings)
fm_unity(fm_algo_recon)
