// The pose stages for the CLI (issue 6): the generic face model from the face shape model's
// mean, and the replay of a recording through pose + Kalman + segmentation with the
// comparison against the ground truth (groundtruth/poses.csv, labels/, frames.csv).
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "algo/core/result.h"
#include "algo/pose/face_model.h"
#include "algo/ssm/shape_model.h"
#include "drivers/depth/fakenect_recording.h"
#include "tools/cli_fwd.h"

namespace fm::tools {

// The face model from the SSM mean (its surface points and its chin landmark, head frame).
Result<pose::FaceModel> face_model_from_ssm(const ssm::ShapeModel& m);

// How the reconstruction finds the head (reconstruct, scan, demo, landmark-study):
// "pose" (default): head pose + Kalman filter + face/neck mask (algo/pose), robust to a room;
// "roi": the nearest-blob sphere stand-in of algo/recon (a plain wall behind, nobody else).
struct HeadFinderOptions {
  std::string finder = "pose";
  std::string pose_model;  // generic face model file (default as scan::load_face_model says)
};
void add_head_finder_options(CLI::App& sub, HeadFinderOptions& o);
// The face model for "pose", nothing for "roi". Errors: those of load_face_model.
Result<std::optional<pose::FaceModel>> head_finder_model(const HeadFinderOptions& o);

struct PoseRun {
  nlohmann::ordered_json report;  // frames, detection, errors, segmentation, timing
  std::string summary;            // a few lines for the user
};

// Errors: the recording's own (kIo, kParse, kNotFound), malformed ground truth (kParse).
// frames_csv (optional): per frame: frame,candidate,found,state,trusted,rms_mm,inlier_share,
// free_space_share,yaw_deg,pitch_deg,roll_deg,x_m,y_m,z_m (filtered pose), mask_pixels.
// replay: a calibrated sensor's intrinsics (recordings without our sidecar use the defaults).
Result<PoseRun> run_pose_recording(const std::filesystem::path& dir, const pose::FaceModel& model, std::string* frames_csv = nullptr,
                                   const ReplayOptions& replay = {});

}  // namespace fm::tools
