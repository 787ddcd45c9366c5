# Head pose, pose filter and face segmentation (issue 6): a generic face model fitted to one
# depth frame by projective point-to-plane ICP, a constant-velocity Kalman filter over the pose,
# and the face + neck mask. Uses algo/recon's frame types (FramePyramid, PointNormalMap, head ROI).
add_library(fm_algo_pose
  face_model.cpp
  pose_angles.cpp
  head_pose.cpp
  pose_filter.cpp
  face_segmenter.cpp
  head_tracker.cpp)
target_link_libraries(fm_algo_pose PUBLIC fm_algo_recon fm_algo_core PRIVATE fm_warnings)
fm_unity(fm_algo_pose)
