// Automatic landmarks for the CLI (issue 7): find and load the face shape model, fit it to a
// mesh, judge whether the fit can be trusted, and report it.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "algo/core/result.h"
#include "algo/ssm/fit_shape_model.h"
#include "algo/ssm/fit_trust.h"
#include "algo/ssm/shape_model.h"

namespace fm::tools {

inline constexpr const char* kShapeModelFileName = "face_model.fmssm";
inline constexpr const char* kShapeModelEnv = "FACEMORPH_SSM_MODEL";

// The model file: `explicit_path` if given, else $FACEMORPH_SSM_MODEL, else face_model.fmssm
// next to the facemorph binary (the build copies it there), else ../share/facemorph/ from the
// binary (the installed layout). Errors: kNotFound naming the places looked at.
Result<std::string> find_shape_model(const std::string& explicit_path);

struct LoadedModel {
  ssm::ShapeModel model;
  std::string path;
};
Result<LoadedModel> load_shape_model(const std::string& explicit_path);

// When a fit is not trusted (the landmarks would be guesses): the rule of algo/ssm/fit_trust.h.
using TrustLimits = ssm::TrustLimits;

// Reasons not to trust the fit (empty = trusted), one short phrase each (ssm::assess_fit).
std::vector<std::string> fit_doubts(const ssm::ShapeFit& fit, const TrustLimits& limits = {});

// {"rms_mm", "inlier_share", "iterations", "scale", "confidence": {...}, "projection_mm": {...}}
nlohmann::ordered_json fit_to_json(const ssm::ShapeFit& fit);

// {"left_eye": [x,y,z], ...} (metres)
nlohmann::ordered_json landmarks_to_json_object(const FaceLandmarks& lm);

}  // namespace fm::tools
