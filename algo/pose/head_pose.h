// Head pose from one depth frame (issue 6, point 1): the generic face model (face region only:
// the neck twists relative to the head) fitted by rigid projective point-to-plane ICP to the
// frame's vertex/normal map (KinectFusion-style association: a model point is projected into
// the image and paired with the frame point of that pixel). Without a prior, ICP starts from a
// few yaw hypotheses around a head-centre candidate (algo/recon head_roi) and the best by a
// truncated-quadratic score wins; with a prior (the Kalman prediction) from that pose only.
// Quality (found): inlier share over the model points that face the camera, and rms.
//
// Frames: T_cam_head maps head-frame points (face_model.h) to the camera (metres). The model's
// origin is the head centre, so T_cam_head.translation() is the head centre in the camera.
// Allocation: the constructor copies the model; estimate()/refine() allocate nothing.
// Deterministic; const methods are thread-safe.
#pragma once

#include <array>
#include <span>
#include <vector>

#include "algo/pose/face_model.h"
#include "algo/recon/recon_types.h"

namespace fm::pose {

struct HeadPoseParams {
  std::array<float, 5> yaw_hypotheses_deg{0.0f, -30.0f, 30.0f, -60.0f, 60.0f};
  int model_stride = 2;             // every n-th face point of the model
  // Pose points: the front of the face only (face region, normal z above min_normal_z, |x|
  // below max_abs_x_m): the ears and the sides of the head differ most between people, and
  // with them the fit to another person jumped by 30+ deg in yaw (measured).
  float min_normal_z = 0.3f;
  float max_abs_x_m = 0.065f;
  int iterations = 14;              // per hypothesis
  int refine_iterations = 8;        // from a prior
  float max_dist_start_m = 0.06f;   // correspondence rejection, shrinking geometrically to ...
  float max_dist_end_m = 0.010f;
  float max_normal_angle_deg = 50.0f;
  float damping = 1e-6f;            // Levenberg term on the normal equations
  // Scale: the generic face is the mean; a person's face is up to ~15 % larger or smaller, and
  // a rigid fit absorbs the difference in depth and an under-rotation (measured: 14 mm and
  // 5 deg of yaw on one subject). The fit estimates a scale of the model (7th unknown, on log
  // scale, with a prior weight per correspondence towards 1), clamped to [min_scale, max_scale].
  bool estimate_scale = true;
  float scale_prior = 0.02f;
  float min_scale = 0.85f, max_scale = 1.15f;
  // Shape: a rigid mean face fits another person's face with a view-dependent bias (measured:
  // a model made from the subject's own head gives 0.3 deg median yaw error where the mean
  // gives 6 deg, the fit trading rotation for translation along the face's near-degenerate
  // direction). With the model's shape modes the fit also estimates their coefficients
  // (MAP: sum of squared point-to-plane residuals + shape_prior_m2 x sum (b_k - c_k)^2, b_k in
  // standard deviations, c the prior's centre, clamped to +-max_shape_sd). The yaw hypotheses
  // run with the mean shape; the best is then refined with the shape.
  // The shape is estimated only from views within max_shape_yaw_deg of facing the camera: the
  // modes are symmetric, and with half of the face hidden they trade against the yaw (measured:
  // a single frame at 55 deg, 5 deg of yaw error with the shape fitted, < 4 without). Other
  // views keep the shape they are given.
  bool estimate_shape = true;
  float max_shape_yaw_deg = 25.0f;
  float shape_prior_m2 = 1e-5f;     // ~ a 3 mm residual per point
  float max_shape_sd = 3.0f;
  float score_dist_m = 0.008f;      // inlier (score) distance at the end
  // Free space: a visible model point whose pixel sees a surface more than free_space_m BEHIND
  // it would have been seen (it is in free space): a flat wall or a box fitted by the face
  // model has its nose there. Occluders in front (a hand) do not count.
  float free_space_m = 0.012f;
  float max_free_space_share = 0.10f;
  // Occlusion (with the sensor's uncropped depth, SensorDepth): a visible model point whose
  // pixel sees a surface more than occluder_m in FRONT of it is hidden (a hand: the crop
  // around the head removes it from the map, not from the sensor's depth). The inlier share is
  // taken over the points not hidden; at most max_occluded_share of them may be hidden.
  float occluder_m = 0.030f;
  float max_occluded_share = 0.8f;
  // Occluders close to the face, inside the crop (issue 14: a glasses frame, 4-14 mm in front
  // of the skin): a model point whose associated frame point lies more than near_occluder_m
  // nearer the camera is out of the fit and counted hidden. Without it the fit follows the
  // rims: on the foreign family (37 heads, 16 with glasses; docs/pose.md "Glasses") tracking
  // fused as few as 10 of ~148 frames (mean 127), with it at least 97 (mean 143). What stands
  // out of the generic model by more (a prominent nose) is left out the same way, and the face
  // around it holds the pose. 0: off.
  float near_occluder_m = 0.006f;
  // found iff inlier share >= min_inlier_share, rms <= max_rms_m, inliers >= min_inliers and
  // free-space share <= max_free_space_share.
  float min_inlier_share = 0.55f;
  float max_rms_m = 0.0025f;        // measured: ~1.3 mm on faces, ~4 mm on a wall
  float min_in_image_share = 0.8f;  // model points facing the camera that project into the image
  int min_inliers = 150;
};

// The sensor's depth before the crop around the head (FramePyramid::converted_m(), level 0),
// for the occlusion test.
struct SensorDepth {
  std::span<const float> depth_m;
  recon::LevelIntrinsics li;
};

struct HeadPose {
  bool found = false;
  Pose T_cam_head = Pose::Identity();
  float scale = 1.0f;        // of the model: p_cam = T_cam_head * (scale * p_model)
  ShapeCoeffs shape;         // of the model's modes (p_model = FaceModel::shaped_point)
  bool shape_fitted = false; // shape estimated in this fit (else the one given)
  float rms_m = 0;           // point-to-plane, inliers
  float inlier_share = 0;    // inliers / model points facing the camera inside the image, not hidden
  float occluded_share = 0;  // visible model points hidden behind an occluder (SensorDepth given)
  int inliers = 0;
  float free_space_share = 0;  // visible model points in front of the observed surface
  int hypothesis = -1;       // index in yaw_hypotheses_deg; -1 = refined from a prior
};

class HeadPoseEstimator {
 public:
  HeadPoseEstimator(const FaceModel& model, const HeadPoseParams& p = {});

  // No prior: hypotheses facing the camera (frontal_rotation() turned by each yaw) centred at
  // head_centre_cam (metres, camera frame). map/li: one pyramid level (level 1 is plenty).
  // sensor (optional): the uncropped depth, for the occlusion test.
  HeadPose estimate(const recon::PointNormalMap& map, const recon::LevelIntrinsics& li,
                    const Vec3f& head_centre_cam, const SensorDepth* sensor = nullptr) const noexcept;
  // From a prior pose (and scale, and shape: the start and the centre of the shape prior),
  // `iterations` ICP steps (refine_iterations if < 0).
  // fit_shape false: the shape stays the one given.
  HeadPose refine(const recon::PointNormalMap& map, const recon::LevelIntrinsics& li, const Pose& initial,
                  float scale = 1.0f, int iterations = -1, const ShapeCoeffs& shape = {},
                  bool fit_shape = true, const SensorDepth* sensor = nullptr) const noexcept;

  const HeadPoseParams& params() const noexcept { return p_; }
  int num_modes() const noexcept { return num_modes_; }  // estimated (0: rigid)

 private:
  HeadPose fit(const recon::PointNormalMap& map, const recon::LevelIntrinsics& li, const Pose& initial,
               float scale, const ShapeCoeffs& shape, int iterations, bool shrink, bool with_shape,
               const SensorDepth* sensor) const noexcept;
  template <int K>  // K: shape coefficients estimated (0: rigid + scale)
  HeadPose fit_impl(const recon::PointNormalMap& map, const recon::LevelIntrinsics& li, const Pose& initial,
                    float scale, const ShapeCoeffs& shape, int iterations, bool shrink, const SensorDepth* sensor) const noexcept;
  Vec3f shaped(std::size_t i, const ShapeCoeffs& c) const noexcept;

  HeadPoseParams p_;
  std::vector<Vec3f> points_;
  std::vector<Vec3f> normals_;
  int num_modes_ = 0;
  std::vector<Vec3f> modes_;  // mode k of point i at [k * points_.size() + i]
};

}  // namespace fm::pose
