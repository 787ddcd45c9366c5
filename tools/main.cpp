// facemorph: the offline CLI. One line on stderr and a non-zero status for every failure.
#include <cstdio>
#include <exception>

#include "tools/commands.h"

int main(int argc, char** argv) {
  try {
    CLI::App app{"facemorph: face measurements from depth scans (Giorgi, Pascali et al. 2016)"};
    app.require_subcommand(1);
    fm::tools::Runner chosen;
    fm::tools::add_features_command(app, chosen);
    fm::tools::add_demo_command(app, chosen);
    fm::tools::add_study_command(app, chosen);
    fm::tools::add_simulate_command(app, chosen);
    fm::tools::add_head_command(app, chosen);
    fm::tools::add_reconstruct_command(app, chosen);
    fm::tools::add_compare_command(app, chosen);
    fm::tools::add_ssm_build_command(app, chosen);
    fm::tools::add_landmarks_command(app, chosen);
    fm::tools::add_scan_command(app, chosen);
    fm::tools::add_landmark_study_command(app, chosen);
    fm::tools::add_pose_command(app, chosen);
    fm::tools::add_pose_model_command(app, chosen);
    fm::tools::add_calibrate_command(app, chosen);
    try {
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
      return app.exit(e);
    } catch (const CLI::ParseError& e) {
      std::fprintf(stderr, "facemorph: %s (see --help)\n", e.what());
      return fm::tools::kExitBadInput;
    }
    if (!chosen) {
      std::fprintf(stderr, "facemorph: no command given (see --help)\n");
      return fm::tools::kExitBadInput;
    }
    return chosen();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "facemorph: internal error: %s\n", e.what());
    return fm::tools::kExitInternal;
  }
}
