// facemorph pose-model-build --out data/pose/head_model.fmhm [--count N] [--cell-m F]
// The generic face model of the pose and segmentation stages (issue 6, docs/pose.md): the
// vertex-wise mean of N generator heads (fixed topology; identity seeds 200000.., sex
// alternating, fat 0.5, size 1), restricted to the template's face and neck regions
// (sim::template_vertex_regions: no hair, no torso), one vertex per cube of --cell-m (the one
// nearest the cube's centre), with area-weighted vertex normals of the mean mesh.
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "sim/head_generator.h"
#include "sim/labels.h"
#include "storage/files/face_model_file.h"
#include "tools/commands.h"

namespace fm::tools {
namespace {

struct PoseModelOptions {
  std::string out;
  int count = 20;
  double cell_m = 0.004;
};

int fail(const std::string& what, int status) {
  std::fprintf(stderr, "facemorph pose-model-build: %s\n", what.c_str());
  return status;
}

std::vector<Vec3> vertex_normals(const TriMesh& m) {
  std::vector<Vec3> n(m.vertices.size(), Vec3::Zero());
  for (const Face& f : m.faces) {
    const Vec3& a = m.vertices[static_cast<std::size_t>(f[0])];
    const Vec3 fn = (m.vertices[static_cast<std::size_t>(f[1])] - a).cross(m.vertices[static_cast<std::size_t>(f[2])] - a);
    for (const VertexId v : f) n[static_cast<std::size_t>(v)] += fn;  // |fn| = 2 x area: area-weighted
  }
  for (Vec3& x : n) x.normalize();
  return n;
}

int run_pose_model(const PoseModelOptions& o) {
  TriMesh mean;
  for (int i = 0; i < o.count; ++i) {
    const sim::HeadParams hp{i % 2 == 0 ? sim::Sex::kFemale : sim::Sex::kMale, static_cast<std::uint32_t>(200000 + i), 0.5, 1.0};
    const sim::GeneratedHead h = sim::generate_head(hp);
    if (i == 0) {
      mean = h.mesh;
    } else {
      for (std::size_t v = 0; v < mean.vertices.size(); ++v) mean.vertices[v] += h.mesh.vertices[v];
    }
  }
  for (Vec3& v : mean.vertices) v /= static_cast<double>(o.count);
  const std::vector<Vec3> normals = vertex_normals(mean);
  const std::span<const sim::PixelLabel> labels = sim::template_vertex_regions();
  if (labels.size() != mean.vertices.size()) return fail("template regions and mesh differ in size", kExitInternal);
  // One vertex per cell, the nearest to its centre; std::map: deterministic order.
  std::map<std::tuple<long, long, long>, std::pair<double, std::size_t>> cells;
  for (std::size_t v = 0; v < mean.vertices.size(); ++v) {
    if (labels[v] != sim::PixelLabel::kFace && labels[v] != sim::PixelLabel::kNeck) continue;
    const Vec3& p = mean.vertices[v];
    const Eigen::Vector3d c = (p / o.cell_m).array().floor();
    const double d = (p - (c.array() + 0.5).matrix() * o.cell_m).squaredNorm();
    const auto key = std::make_tuple(static_cast<long>(c.x()), static_cast<long>(c.y()), static_cast<long>(c.z()));
    auto it = cells.find(key);
    if (it == cells.end() || d < it->second.first) cells[key] = {d, v};
  }
  pose::FaceModel m;
  m.spacing_m = static_cast<float>(o.cell_m);
  for (const auto& [key, dv] : cells) {
    const std::size_t v = dv.second;
    m.points.push_back(mean.vertices[v].cast<float>());
    m.normals.push_back(normals[v].cast<float>());
    m.region.push_back(labels[v] == sim::PixelLabel::kFace ? pose::FaceRegion::kFace : pose::FaceRegion::kNeck);
  }
  if (auto s = write_face_model(o.out, m); !s) return fail(s.error().message, kExitBadInput);
  int face = 0;
  for (const pose::FaceRegion r : m.region) face += r == pose::FaceRegion::kFace;
  std::printf("facemorph pose-model-build: mean of %d heads, %zu points (%d face, %zu neck) -> %s\n", o.count, m.points.size(),
              face, m.points.size() - static_cast<std::size_t>(face), o.out.c_str());
  return kExitOk;
}

}  // namespace

void add_pose_model_command(CLI::App& app, Runner& chosen) {
  auto o = std::make_shared<PoseModelOptions>();
  CLI::App* sub = app.add_subcommand("pose-model-build", "generic face model (face + neck) for pose and segmentation");
  sub->add_option("--out", o->out, "output file (.fmhm)")->required();
  sub->add_option("--count", o->count, "generator heads averaged")->check(CLI::Range(1, 1000))->capture_default_str();
  sub->add_option("--cell-m", o->cell_m, "one point per cube of this size (metres)")->check(CLI::Range(0.001, 0.05))->capture_default_str();
  sub->callback([o, &chosen] { chosen = [o] { return run_pose_model(*o); }; });
}

}  // namespace fm::tools
