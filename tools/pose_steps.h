// The pose stages for the CLI (issue 6): the generic face model from the face shape model's
// mean, and the replay of a recording through pose + Kalman + segmentation with the
// comparison against the ground truth (groundtruth/poses.csv, labels/, frames.csv).
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "algo/core/result.h"
#include "algo/pose/face_model.h"
#include "algo/ssm/shape_model.h"

namespace fm::tools {

// The face model from the SSM mean (its surface points and its chin landmark, head frame).
Result<pose::FaceModel> face_model_from_ssm(const ssm::ShapeModel& m);

struct PoseRun {
  nlohmann::ordered_json report;  // frames, detection, errors, segmentation, timing
  std::string summary;            // a few lines for the user
};

// Errors: the recording's own (kIo, kParse, kNotFound), malformed ground truth (kParse).
Result<PoseRun> run_pose_recording(const std::filesystem::path& dir, const pose::FaceModel& model);

}  // namespace fm::tools
