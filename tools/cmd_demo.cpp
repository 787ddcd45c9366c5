// facemorph demo [--out DIR]: the main job on a built-in default. Until the sensor pipeline
// exists, it generates the procedural head, writes it and its landmarks as files, reads them
// back and measures them, i.e. exactly what `facemorph features` does on a user's files.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "sim/simple_head.h"
#include "storage/files/landmarks_json.h"
#include "storage/files/ply.h"
#include "tools/commands.h"
#include "tools/measurement_report.h"

namespace fm::tools {
namespace {

struct DemoOptions {
  std::string out_dir = "demo-out";
  bool json = false;
};

int run_demo(const DemoOptions& o) {
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "facemorph demo: cannot create %s: %s\n", o.out_dir.c_str(), ec.message().c_str());
    return kExitBadInput;
  }
  const sim::SimpleHead head = sim::make_simple_head();
  const std::filesystem::path mesh_path = std::filesystem::path(o.out_dir) / "head.ply";
  const std::filesystem::path lm_path = std::filesystem::path(o.out_dir) / "landmarks.json";
  if (auto s = write_ply(mesh_path, head.mesh); !s) {
    std::fprintf(stderr, "facemorph demo: %s\n", s.error().message.c_str());
    return kExitBadInput;
  }
  if (auto s = write_landmarks_json(lm_path, head.landmarks); !s) {
    std::fprintf(stderr, "facemorph demo: %s\n", s.error().message.c_str());
    return kExitBadInput;
  }
  auto mesh = read_ply(mesh_path);
  auto lm = read_landmarks_json(lm_path);
  if (!mesh || !lm) {
    std::fprintf(stderr, "facemorph demo: %s\n", (!mesh ? mesh.error() : lm.error()).message.c_str());
    return kExitInternal;
  }
  FaceMeasurer measurer(*mesh);
  MeasurementParams p;
  auto m = measurer.measure(*lm, p);
  if (!m) {
    std::fprintf(stderr, "facemorph demo: %s\n", m.error().message.c_str());
    return kExitInternal;
  }
  if (o.json) {
    std::printf("%s\n", measurements_to_json(*m, p).dump(2).c_str());
    return kExitOk;
  }
  std::printf("facemorph demo: procedural head (%zu vertices, %zu faces) written to %s and %s\n",
              mesh->num_vertices(), mesh->num_faces(), mesh_path.c_str(), lm_path.c_str());
  std::printf("%s", measurements_to_text(*m).c_str());
  std::printf("(the same as: facemorph features --mesh %s --landmarks %s)\n", mesh_path.c_str(), lm_path.c_str());
  return kExitOk;
}

}  // namespace

void add_demo_command(CLI::App& app, Runner& chosen) {
  auto o = std::make_shared<DemoOptions>();
  CLI::App* sub = app.add_subcommand("demo", "measure a built-in procedural head (no hardware, no input files)");
  sub->add_option("--out", o->out_dir, "directory for head.ply and landmarks.json")->capture_default_str();
  sub->add_flag("--json", o->json, "print one JSON object");
  sub->callback([o, &chosen] { chosen = [o] { return run_demo(*o); }; });
}

}  // namespace fm::tools
