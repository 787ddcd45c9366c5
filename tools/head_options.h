// The head a command works on: generated (--subject-seed, --sex, --fat, --size) or brought by the
// user (--head H.ply --landmarks L.json: metres, +y up, +z out of the face).
#pragma once

#include <cstdint>
#include <string>

#include "algo/core/result.h"
#include "algo/mesh/tri_mesh.h"
#include "sim/acquisition.h"
#include "sim/kinect_simulator.h"
#include "tools/cli_fwd.h"

namespace fm::tools {

struct HeadChoice {
  std::string family = "ours";  // ours (sim/head_generator) | foreign (sim/foreign_head, never in a model's training)
  std::uint32_t subject_seed = 1;
  std::string sex = "f";
  double fat = 0.0;
  double size = 1.0;
  std::string head_path, landmarks_path;
};

struct HeadModel {
  TriMesh mesh;
  FaceLandmarks landmarks;
  std::string description;  // e.g. "generated head (seed 3, f, fat 0.50, size 1.00)"
  sim::HeadExtras extras;   // foreign heads: glasses, beard (what the sensor sees beyond the skin)
};

void add_head_options(CLI::App& sub, HeadChoice& choice);

// The simulated sensor's systematic errors (sim::SensorErrors; docs/sensor_errors.md):
// --focal-error, --depth-distortion-mm, --banding-raw, --banding-period-px, --noise-correlation,
// --unit-seed.
void add_sensor_error_options(CLI::App& sub, sim::SensorErrors& errors);
Result<HeadModel> load_head(const HeadChoice& choice);

}  // namespace fm::tools
