// The steps the CLI commands share: write a simulated recording, replay a recording through
// the scan pipeline (scan/scan_session.h, shared with the daemon) and compare it with the
// recording's ground truth when it has one. `simulate`, `reconstruct`, `scan` and `demo` are
// thin wrappers around these.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include <nlohmann/json.hpp>

#include "algo/core/result.h"
#include "algo/mesh/tri_mesh.h"
#include "algo/pose/face_model.h"
#include "drivers/depth/fakenect_recording.h"
#include "algo/ssm/shape_model.h"
#include "scan/scan_session.h"
#include "sim/acquisition.h"
#include "sim/calibration_board.h"
#include "tools/cli_fwd.h"
#include "tools/head_options.h"

namespace fm::tools {

struct SimulationSpec {
  sim::AcquisitionParams acq;
  std::string noise = "kinect1";     // kinect1 | none
  std::string background = "wall";   // wall | none
  std::string preview_png;           // first depth frame as PNG, if set
  std::string scene = "clean";       // clean | room (hair cap, chair, second person, wall 2 m behind, hand 60:70)
  bool labels = false;               // write groundtruth/labels/NNNN.pgm and frames.csv (always with clutter)
  // "facemorph": our recording (sidecar, groundtruth/ inside). "fakenect-record": exactly what
  // libfreenect's fakenect-record writes (no sidecar; accelerometer dumps after each depth
  // frame and RGB frames every rgb_every depth frames interleaved; wall-clock time stamps); the
  // ground truth only if groundtruth_dir is given, outside the recording.
  std::string format = "facemorph";
  bool accel = false;                // facemorph format: also the accelerometer dumps
  int rgb_every = 6;                 // fakenect-record: an RGB frame every N depth frames (5 Hz)
  std::string groundtruth_dir;       // default: DIR/groundtruth (facemorph format), none (fakenect-record)
  // "raw11": the simulated Kinect's 11-bit disparity as libfreenect gives it. "mm": the same
  // frames in millimetres as OpenNI2 gives them (round(z * 1000), 0 = no data; sidecar
  // "depth_format": "mm"; facemorph format only).
  std::string depth_format = "raw11";
  sim::SensorErrors errors;          // a real unit's systematic errors (all off: the ideal sensor)
};

// The simulated unit's systematic errors as the sidecar and the studies record them.
nlohmann::ordered_json sensor_errors_to_json(const sim::SensorErrors& e);

// True when the recording carries clutter (room scene, a hand, empty frames): then the label
// images and frames.csv are written whatever `labels` says.
bool has_clutter(const SimulationSpec& spec);

// Writes the fakenect recording of `head` under `dir` (which must not hold one), with its
// sidecar and ground truth. Returns the number of frames written.
Result<int> write_simulated_recording(const HeadModel& head, const SimulationSpec& spec, const std::filesystem::path& dir);

// Writes a recording of the calibration board (`simulate --scene board`): the board held still
// at `pose`, spec.acq.frames frames with spec's noise, seed, sensor errors and format; the
// ground truth (groundtruth/board.json: the unit's true intrinsics, the holes' centres) where
// write_simulated_recording puts it. Returns the number of frames written.
Result<int> write_board_recording(const SimulationSpec& spec, const calib::BoardTarget& target, const sim::BoardPose& pose,
                                  const std::filesystem::path& dir);

struct ReconstructionRun {
  std::unique_ptr<scan::ScanSession> session;  // after build_surface(): label_and_measure() may follow
  nlohmann::ordered_json profile;  // frames, per-stage median/p95 ms, poisson_ms, total_s, peak_rss_mb
  std::string summary;             // one line for the user
  const TriMesh& mesh() const { return session->mesh(); }  // trimmed, head frame, metres
};

// The options of commands that read a recording: --intrinsics FILE (a calibrated sensor's).
struct RecordingOptions {
  std::string intrinsics;
};
void add_recording_options(CLI::App& sub, RecordingOptions& o);
// The replay options they give. Errors: the intrinsics file's.
Result<ReplayOptions> replay_options(const RecordingOptions& o);
// The one-line notice for a recording without our sidecar, or "".
std::string recording_notice(const ReplayReport& r, const Intrinsics& K);
// The profile's "recording" object: what the reader listed, skipped and found.
nlohmann::ordered_json recording_report_json(const ReplayReport& r, const SensorInfo& info);

// Replays `dir` through a scan session (every frame, in order) and builds its surface.
// Errors: the recording's own (kParse, kNotFound, ...), kNumerical when nothing usable was
// fused or the mesh cannot be made clean.
// pose_model (optional): use the head pose + segmentation stage (algo/pose HeadTracker)
// with this generic face instead of the head-ROI stand-in. shape_model (optional): lets the
// caller run session->label_and_measure(). frames_csv (optional): filled with one line per
// frame (head found, trusted, fused, tracking quality, re-seeded, mask pixels).
// The profile's lost_runs / longest_lost_run: the runs of consecutive frames with a head whose
// tracking was lost (the recovery); longest_unfused_run: the longest run of frames not fused
// after the first fused one (lost, or not trusted: a hand over the face). With ground truth
// (groundtruth/poses.csv) the profile adds the trajectory errors (and scan_pose with the pose finder).
// A recording without our sidecar (fakenect-record's) is read with the Kinect v1 defaults or
// `replay.intrinsics`, and one notice line says so on stderr.
Result<ReconstructionRun> reconstruct_recording(const std::filesystem::path& dir, const pose::FaceModel* pose_model = nullptr,
                                                std::string* frames_csv = nullptr, const ssm::ShapeModel* shape_model = nullptr,
                                                const ReplayOptions& replay = {});

// The profile keys of a scan's post-capture work (landmarks_ms, measure_ms and
// after_last_frame_ms = Poisson + trim + smoothing + fit + measurements).
void add_verdict_timings(nlohmann::ordered_json& profile, const scan::ScanVerdict& v);

// Ground-truth head poses of a simulated recording (groundtruth/poses.csv, T_cam_head per
// frame), or an empty vector when the recording has none. A present but malformed file is an error.
Result<std::vector<Eigen::Isometry3d>> read_true_poses(const std::filesystem::path& dir, std::size_t frames);

// Exit status for reconstruction errors: 3 when the recording is valid but holds no usable head.
int reconstruction_exit_status(const Error& e);

}  // namespace fm::tools
