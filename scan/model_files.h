// Where the scan's two committed models are found and how they are loaded, for the CLI and the
// daemon alike: the face shape model (landmarks, data/ssm) and the generic face model of the
// pose stage (data/pose).
#pragma once

#include <string>

#include "algo/core/result.h"
#include "algo/pose/face_model.h"
#include "algo/ssm/shape_model.h"

namespace fm::scan {

inline constexpr const char* kShapeModelFileName = "face_model.fmssm";
inline constexpr const char* kShapeModelEnv = "FACEMORPH_SSM_MODEL";
inline constexpr const char* kFaceModelFileName = "head_model.fmhm";
inline constexpr const char* kFaceModelEnv = "FACEMORPH_POSE_MODEL";

// A model file: `explicit_path` if given, else $env, else `file_name` next to the running
// binary (the build copies the models there), else ../share/facemorph/ from the binary (the
// installed layout: /usr/bin or /usr/sbin -> /usr/share/facemorph). Errors: kNotFound naming
// the places looked at and `how_to_build`.
Result<std::string> find_model_file(const std::string& explicit_path, const char* env, const char* file_name,
                                    const std::string& what, const std::string& how_to_build);

struct LoadedShapeModel {
  ssm::ShapeModel model;
  std::string path;
};
Result<LoadedShapeModel> load_shape_model(const std::string& explicit_path);

struct LoadedFaceModel {
  pose::FaceModel model;
  std::string path;
};
Result<LoadedFaceModel> load_face_model(const std::string& explicit_path);

}  // namespace fm::scan
