// One scan, frame by frame: the pipeline that the CLI (`facemorph scan`, `reconstruct`, `demo`,
// `landmark-study`) and the daemon (`facemorphd`) share (issue 15, point 1).
//
//   start() -> push(frame) per frame as it arrives -> build_surface() -> label_and_measure()
//   (or finish() for both)
//
// push(): the head finder (algo/pose: head pose + Kalman filter + face/neck mask; or the
// recon head-ROI stand-in) and the reconstruction core (ICP + TSDF fusion). build_surface():
// oriented points -> screened Poisson -> trim to the observed face and neck -> Taubin smoothing.
// label_and_measure(): the face shape model fit (four landmarks), the trust rule (scan_trust.h),
// the four measurements. No ground truth is read or compared here (that belongs to the
// studies and tests, tools/); the session records what a caller needs for it (frame records).
//
// Frames: width x height uint16 samples of config().encoding (Kinect 11-bit disparity as
// libfreenect and fakenect give it, or millimetres as OpenNI2 gives it) with the sensor's
// intrinsics. Both go through the same conversion table (recon::FramePyramid).
//
// Memory: the constructor allocates everything the frames need (volume, pyramids, tracker,
// ICP workspaces, the per-frame records and timing samples for config().max_frames frames) and
// the post-capture buffers it can size (points, Poisson grids, the closed mesh); start() reuses
// them in place. push() allocates nothing (tested with a counting operator new). The
// post-capture stages allocate bounded, per-scan temporaries (trim, topology, shape fit,
// geodesics), freed before finish() returns.
//
// Timing: the session reads std::chrono::steady_clock around each stage (the one non-pure
// thing it does; algo/ reads no clock). Results other than the timings are deterministic: the
// same frames give the same mesh and measurements, bit for bit.
// Thread-safety: none; one session per worker thread.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "algo/core/camera.h"
#include "algo/core/result.h"
#include "algo/features/face_measurements.h"
#include "algo/mesh/mesh_checks.h"
#include "algo/mesh/mesh_topology.h"
#include "algo/mesh/tri_mesh.h"
#include "algo/pose/face_model.h"
#include "algo/pose/head_tracker.h"
#include "algo/recon/reconstructor.h"
#include "algo/ssm/fit_shape_model.h"
#include "algo/ssm/shape_model.h"
#include "algo/surface/poisson_reconstructor.h"
#include "algo/surface/smooth_mesh.h"
#include "algo/surface/trim_to_observed.h"
#include "scan/scan_trust.h"

namespace fm::scan {

// How the head is found in each frame.
enum class HeadFinder : std::uint8_t {
  kPose,  // head pose + Kalman filter + face/neck mask (algo/pose): a real room
  kRoi,   // nearest blob, a sphere around its top (algo/recon head_roi): a plain wall behind
};

struct ScanConfig {
  Intrinsics intrinsics;                                  // of the depth image
  DepthEncoding encoding = DepthEncoding::kKinectDisparity11;
  HeadFinder head_finder = HeadFinder::kPose;             // kPose needs ScanModels::face
  int max_frames = 600;                                   // frames one scan may push (records, timings)
  recon::ReconstructorConfig recon;                       // its intrinsics/encoding are set from above
  pose::HeadTrackerConfig tracker;                        // likewise
  // 2.2 mm cells for every scan (up to 144 x 2.2 = 317 mm of padded box, the face and neck of
  // the largest heads; a larger box gets larger cells): the surface's detail no longer follows
  // the scan's extent (issue 14: with 128 cells over the box the cell ran 2.12-2.45 mm).
  // Measured on both families (docs/pose.md, the end): foreign trusted noses 1.56 -> 1.32 mm.
  PoissonConfig poisson{.max_resolution = 144, .cell_m = 0.0022};
  TrimParams trim;
  SmoothParams smooth;
  ssm::FitParams fit;
  TrustLimits trust;
  MeasurementParams measure;
};

// The models a session borrows (they must outlive it). face: required for HeadFinder::kPose.
// shape: required for label_and_measure(); a reconstruction-only session may leave it null.
struct ScanModels {
  const ssm::ShapeModel* shape = nullptr;
  const pose::FaceModel* face = nullptr;
};

// What happened to one frame (also kept per frame in frame_records()).
struct FrameRecord {
  std::int32_t index = 0;      // 0-based within the scan
  double time_s = 0.0;         // the caller's time stamp
  bool head_found = false;     // a head (ROI, or the pose track) was there
  bool trusted = false;        // the head's pose is trusted (pose finder), or head_found (ROI)
  bool fused = false;
  bool reseeded = false;
  bool tracked = false;        // head_found and tracking not lost: T_world_cam is an estimate
  recon::TrackQuality quality = recon::TrackQuality::kLost;
  std::int32_t mask_pixels = 0;
  recon::Pose T_world_cam = recon::Pose::Identity();
  bool pose_valid = false;     // the pose finder's head pose of this frame (measured, else filtered)
  bool pose_measured = false;
  recon::Pose T_cam_head = recon::Pose::Identity();
};

// Per-stage wall times of the frames pushed so far (ms). Stage index: recon::Stage.
struct StageSamples {
  std::array<std::vector<double>, recon::kNumStages> stage_ms;
  std::vector<double> frame_ms;  // whole frame, head stage included
  std::vector<double> core_ms;   // the core's four stages only
};

// The surface of a scan (build_surface()).
struct SurfaceReport {
  std::size_t points = 0;      // oriented samples extracted from the volume
  MeshReport mesh;             // of the trimmed, smoothed mesh
  double poisson_ms = 0.0, trim_ms = 0.0, smooth_ms = 0.0;
};

// The landmarks, trust and measurements of a scan (label_and_measure()).
struct ScanVerdict {
  std::optional<ssm::ShapeFit> fit;            // absent if the fit itself failed
  std::optional<FaceMeasurements> measurements; // present iff trusted
  bool trusted = false;
  std::vector<std::string> reasons;            // why not trusted, in the order found
  // AB apart (issue 14): an AB whose path does not run below the chin is not the paper's AB; the
  // scan stays trusted for the other three and AB is not (ab_reason says why).
  bool ab_trusted = false;
  std::string ab_reason;
  double fit_ms = 0.0, measure_ms = 0.0;
};

// Frame counts and runs of a scan.
struct FrameSummary {
  int total = 0, fused = 0, lost = 0, without_head = 0;
  int frames_with_head_span = 0;  // frames from the first with a head to the last pushed
  std::vector<int> lost_runs;     // lengths of runs of consecutive lost frames
  int longest_lost_run = 0, longest_unfused_run = 0;
};

class ScanSession {
 public:
  // Allocates every buffer (see above). Pre: models as ScanConfig says (FM_ASSERT), intrinsics
  // with width, height divisible by 4, max_frames > 0.
  ScanSession(const ScanConfig& cfg, const ScanModels& models);
  ~ScanSession();
  ScanSession(const ScanSession&) = delete;
  ScanSession& operator=(const ScanSession&) = delete;

  // Starts a new scan in place (no allocation): the volume, tracker, records and timings reset.
  // gravity_cam: the sensor's gravity (unit vector, camera frame: x right, y down, z forward)
  // from its accelerometer, if it has one: the mesh is then levelled, its +y up by gravity
  // rather than by the sensor's own tilt (the person's head pitch stays in the mesh).
  void start(std::optional<Vec3> gravity_cam = std::nullopt) noexcept;

  // One frame (width*height samples of the configured encoding), time_s its time stamp
  // (seconds, increasing). Returns its record. Once max_frames frames were pushed, further
  // frames are ignored and the returned record has index -1. Allocates nothing.
  const FrameRecord& push(std::span<const std::uint16_t> samples, double time_s) noexcept;

  // Told of each stage's end after the session's own timing (e.g. tests/bench's instruction
  // counts); nullptr = none. Not owned; it must outlive the pushes.
  void set_stage_observer(recon::StageObserver* observer) noexcept;

  int frames_pushed() const noexcept { return static_cast<int>(records_.size()); }
  int frames_fused() const noexcept { return fused_; }
  // Frames pushed since the first fused one (inclusive); 0 before that.
  int frames_since_first_fused() const noexcept { return first_fused_ < 0 ? 0 : frames_pushed() - first_fused_; }
  const std::vector<FrameRecord>& frame_records() const noexcept { return records_; }
  const StageSamples& stage_samples() const noexcept { return samples_; }
  FrameSummary frame_summary() const;

  // The frame that set the world (first fused), -1 if none; the pose finder's head pose there.
  int world_frame() const noexcept { return world_frame_; }
  const Eigen::Isometry3d& T_cam_head_at_world_frame() const noexcept { return T_cam_head0_; }
  // The volume centre (world frame): the head's centre, the pivot of trajectory errors.
  Vec3 volume_centre_world() const noexcept;

  // After the last frame: points -> Poisson -> trim -> smooth. Errors: kNumerical when nothing
  // was fused ("no head in view in any of the N frames"), too little surface, or the mesh cannot
  // be made clean; the errors of the stages.
  Result<SurfaceReport> build_surface();
  // The mesh of the last successful build_surface() (head frame: +y up, +z out of the face,
  // metres; levelled by gravity when start() had it, else with the sensor's tilt kept, see
  // recon::Reconstructor). Empty before.
  const TriMesh& mesh() const noexcept { return mesh_; }

  // After build_surface(): the shape model fit, the trust rule (frames fused, fit, landmarks,
  // the measurements' own conditions) and the four measurements if trusted. Pre: a shape model.
  ScanVerdict label_and_measure();

  const ScanConfig& config() const noexcept { return cfg_; }
  // The measurement parameters label_and_measure() uses (e.g. the AB lambdas a command chose).
  void set_measure_params(const MeasurementParams& p) noexcept { cfg_.measure = p; }

 private:
  class Timer;

  ScanConfig cfg_;
  ScanModels models_;
  recon::Reconstructor rec_;
  std::unique_ptr<pose::HeadTracker> tracker_;
  std::unique_ptr<Timer> timer_;
  PoissonReconstructor poisson_;
  std::vector<FrameRecord> records_;
  StageSamples samples_;
  FrameRecord ignored_;
  std::vector<Vec3> points_, normals_;
  TriMesh closed_, mesh_;
  // mesh_'s topology from the trim, shared by smoothing, the mesh check and the measurements
  // (one build instead of four); dropped once the measurements have it, and at start().
  std::optional<MeshTopology> topo_;
  std::optional<Vec3> gravity_cam_;
  double prev_time_s_ = 0.0;
  int fused_ = 0, first_fused_ = -1, first_head_ = -1, world_frame_ = -1;
  Eigen::Isometry3d T_cam_head0_ = Eigen::Isometry3d::Identity();
  Vec3 volume_centre_ = Vec3::Zero();
};

}  // namespace fm::scan
