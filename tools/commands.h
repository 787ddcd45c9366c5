// The facemorph CLI commands. Each registers its subcommand on the CLI11 app; when the user
// picks it, parsing stores its runner in `chosen`, which main() then calls for the exit status.
#pragma once

#include <functional>

#include <CLI/CLI.hpp>

namespace fm::tools {

inline constexpr int kExitOk = 0;
inline constexpr int kExitInternal = 1;      // a bug or an unexpected failure
inline constexpr int kExitBadInput = 2;      // unreadable or invalid input, bad arguments
inline constexpr int kExitNotMeasurable = 3; // valid input, but a measurement cannot be taken

using Runner = std::function<int()>;

void add_features_command(CLI::App& app, Runner& chosen);
void add_demo_command(CLI::App& app, Runner& chosen);
void add_study_command(CLI::App& app, Runner& chosen);
void add_simulate_command(CLI::App& app, Runner& chosen);
void add_head_command(CLI::App& app, Runner& chosen);
void add_reconstruct_command(CLI::App& app, Runner& chosen);
void add_compare_command(CLI::App& app, Runner& chosen);
void add_ssm_build_command(CLI::App& app, Runner& chosen);
void add_landmarks_command(CLI::App& app, Runner& chosen);
void add_scan_command(CLI::App& app, Runner& chosen);
void add_landmark_study_command(CLI::App& app, Runner& chosen);
void add_pose_command(CLI::App& app, Runner& chosen);
void add_pose_model_command(CLI::App& app, Runner& chosen);
void add_calibrate_command(CLI::App& app, Runner& chosen);

}  // namespace fm::tools
