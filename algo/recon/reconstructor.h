// The reconstruction core per frame (DESIGN.md data flow): preprocess -> head ROI (stand-in,
// head_roi.h: the sphere is fused, only its part above the chin is tracked) -> ICP against the
// model raycast -> TSDF fusion -> raycast; after the last frame, oriented points on the zero
// level set in the head frame.
//
// Frames: world = the camera frame of the first frame in which a head was found, attached to
// the head (the sensor is fixed, the head moves; T_world_cam of frame k is the inverse of the
// head motion from that first frame to frame k). The volume is centred on the head-ROI centre
// of that first frame. Output (extract_points) frame "head": p_head = diag(1,-1,-1) (p_world -
// c), c = the volume centre (about the head's centre): +x the sensor's right (the subject's
// left), +y up, +z out of the face, as DESIGN.md wants, EXCEPT that any tilt of the sensor at
// the first frame is kept (the simulated sensor looks up by ~10 deg; the later pose/landmark
// stages align the head properly).
//
// Allocation: the constructor allocates everything (pyramid, volume, model maps, ICP rows);
// process_frame() allocates nothing. Not thread-safe; one instance per worker thread.
// Deterministic: the same frames give bit-identical output. No clock inside (STYLE G4): the
// caller times the stages.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "algo/core/camera.h"
#include "algo/core/types.h"
#include "algo/recon/head_roi.h"
#include "algo/recon/icp.h"
#include "algo/recon/preprocess.h"
#include "algo/recon/raycast.h"
#include "algo/recon/surface_points.h"
#include "algo/recon/tsdf_volume.h"

namespace fm::recon {

struct ReconstructorConfig {
  Intrinsics intrinsics;
  PreprocessParams preprocess;
  HeadRoiParams roi;
  VolumeConfig volume;
  RaycastParams raycast;
  IcpParams icp;
  SurfacePointParams surface;
  // Fuse frames tracked with quality kPoor (kLost never is). On by default: a poor inlier ratio
  // mostly means that the frame sees surface the model does not have yet (the first frames,
  // a new side of the face), which is exactly what fusion must add.
  bool fuse_poor = true;
};

// What a head tracker that runs before the core (algo/pose: pose, Kalman filter, face
// segmentation) says of the frame it prepared (process_prepared()).
struct HeadGuide {
  Vec3f centre_cam = Vec3f::Zero();  // head centre, camera frame: the volume is placed here,
                                     // tracking ignores points more than roi.track_below_centre_m below it
  bool trusted = true;               // frames are fused (and the volume placed) only if trusted
  bool has_pose = false;             // T_cam_head holds this frame's head pose: it seeds ICP after a loss
  Pose T_cam_head = Pose::Identity();
};

struct FrameResult {
  bool head_found = false;  // a head was found (ROI, or the caller's guide); if not, nothing else happened
  bool fused = false;
  TrackQuality quality = TrackQuality::kLost;
  Pose T_world_cam = Pose::Identity();  // the estimate; the last accepted pose when lost
  IcpResult icp;                        // default (iterations 0) for the first frame
  int roi_pixels = 0;                   // level-0 pixels kept by the ROI
  bool reseeded = false;                // ICP from the last pose failed and ran again from the head pose
};

// Stages of one frame, for callers that time them (algo reads no clock, STYLE G4).
// kHead is reported by callers that run a head tracker before the core (algo/pose
// process_guided: raw frame in, head pose, Kalman filter, face segmentation); kPreprocess then
// covers what the core adds (the mask applied, the levels rebuilt).
enum class Stage : std::uint8_t { kPreprocess, kTrack, kIntegrate, kRaycast, kHead };
inline constexpr std::size_t kNumStages = 5;

// Called when a stage of process_frame() ends; the caller reads its own clock there.
class StageObserver {
 public:
  virtual ~StageObserver() = default;
  virtual void stage_done(Stage stage) noexcept = 0;
};

class Reconstructor {
 public:
  explicit Reconstructor(const ReconstructorConfig& cfg);

  // raw: one frame of 11-bit Kinect disparities (kKinectNoData = none), width*height values.
  // The first frame with a head places the volume and is fused at the identity; later frames
  // are tracked from the last accepted pose against the model raycast from that pose; lost
  // frames are not fused and leave the pose and model as they were, so a later frame can
  // recover. Pre: raw.size() == width*height (else FM_ASSERT). Allocates nothing.
  // `observer` (optional) hears the end of each stage that ran.
  FrameResult process_frame(std::span<const std::uint16_t> raw, StageObserver* observer = nullptr) noexcept;
  // For callers that find and segment the head themselves (one mechanism: process_frame() is
  // this with the ROI stand-in as the guide): prepare frame_to_prepare() (convert_raw or
  // load_raw, masking, build_levels), then call process_prepared(). Tracking starts from the
  // last accepted pose; if that fails and the guide has a head pose, ICP runs once more from
  // the last accepted pose moved by the head motion the poses measured since then. Frames are
  // fused only when guide.trusted. Allocates nothing.
  FramePyramid& frame_to_prepare() noexcept { return frame_; }
  FrameResult process_prepared(const HeadGuide& guide, StageObserver* observer = nullptr) noexcept;

  // Oriented points on the zero level set, head frame (see above), metres; clears and refills
  // both vectors (capacity reused). Empty before the first fused frame.
  void extract_points(std::vector<Vec3>& points, std::vector<Vec3>& normals) const;
  // The output frame: p_head = T_head_world() * p_world.
  Eigen::Isometry3d T_head_world() const noexcept;

  // Starts a new scan in place (no allocation).
  void reset() noexcept;

  bool initialized() const noexcept { return initialized_; }
  int frames_fused() const noexcept { return frames_fused_; }
  const TsdfVolume& volume() const noexcept { return volume_; }
  const FramePyramid& frame() const noexcept { return frame_; }
  const ModelPyramid& model() const noexcept { return model_; }
  const ReconstructorConfig& config() const noexcept { return cfg_; }

 private:
  void fuse_and_predict(const Pose& T_world_cam, StageObserver* observer) noexcept;

  ReconstructorConfig cfg_;
  FramePyramid frame_;
  TsdfVolume volume_;
  DepthTiles tiles_;
  ModelPyramid model_;
  IcpWorkspace icp_ws_;
  Pose T_last_ = Pose::Identity();
  Pose T_cam_head_last_ = Pose::Identity();  // the guide's head pose at the last accepted frame
  bool has_head_last_ = false;
  bool initialized_ = false;
  int frames_fused_ = 0;
};

}  // namespace fm::recon
