// facemorph pose-model-build --out data/pose/head_model.fmhm [--count N] [--modes K] [--cell-m F]
//                             [--scalp-m F] [--scalp-front-deg F]
// The generic face model of the pose and segmentation stages (issue 6, docs/pose.md): the
// vertex-wise mean of N generator heads (fixed topology; identity seeds 200000.., sex
// alternating, fat spread evenly over 0..1 within each sex, size 1: the fit estimates a
// scale), restricted to the template's face and neck regions (sim::template_vertex_regions:
// no hair, no torso), one vertex per cube of --cell-m (the one nearest the cube's centre), with
// area-weighted vertex normals of the mean mesh; and the K principal components of the N heads
// over those vertices, each scaled by its standard deviation. Then the scalp's strip
// (pose::FaceRegion::kScalp, for the mask only): the hair-labelled vertices within --scalp-m of
// a face vertex and within --scalp-front-deg of the front midline, one per cube not already
// holding a face or neck point, appended after those (their modes: the same components'
// vertex-wise values), so that the points the pose fit uses are the same with or without it.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <numbers>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Eigenvalues>

#include "sim/head_generator.h"
#include "sim/labels.h"
#include "storage/files/face_model_file.h"
#include "tools/commands.h"

namespace fm::tools {
namespace pose_model_command {  // this command's own names (fm_tools_lib is a unity build)
namespace {

struct PoseModelOptions {
  std::string out;
  int count = 100;
  int modes = 12;
  double cell_m = 0.004;
  double scalp_m = 0.025;
  double scalp_front_deg = 60.0;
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
  std::vector<std::vector<Vec3>> heads;  // vertices of each head
  const int per_sex = (o.count + 1) / 2;
  for (int i = 0; i < o.count; ++i) {
    const double fat = (static_cast<double>(i / 2) + 0.5) / static_cast<double>(per_sex);
    const sim::HeadParams hp{i % 2 == 0 ? sim::Sex::kFemale : sim::Sex::kMale, static_cast<std::uint32_t>(200000 + i), fat, 1.0};
    sim::GeneratedHead h = sim::generate_head(hp);
    if (i == 0) {
      mean = h.mesh;
    } else {
      for (std::size_t v = 0; v < mean.vertices.size(); ++v) mean.vertices[v] += h.mesh.vertices[v];
    }
    heads.push_back(std::move(h.mesh.vertices));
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
  std::map<std::tuple<long, long, long>, std::pair<double, std::size_t>> scalp_cells;
  if (o.scalp_m > 0.0) {
    std::vector<Vec3> face;
    for (std::size_t v = 0; v < mean.vertices.size(); ++v) {
      if (labels[v] == sim::PixelLabel::kFace) face.push_back(mean.vertices[v]);
    }
    const double r2 = o.scalp_m * o.scalp_m;
    for (std::size_t v = 0; v < mean.vertices.size(); ++v) {
      if (labels[v] != sim::PixelLabel::kHair) continue;
      const Vec3& p = mean.vertices[v];
      if (std::atan2(std::abs(p.x()), p.z()) * 180.0 / std::numbers::pi > o.scalp_front_deg) continue;
      if (std::none_of(face.begin(), face.end(), [&](const Vec3& q) { return (q - p).squaredNorm() <= r2; })) continue;
      const Eigen::Vector3d c = (p / o.cell_m).array().floor();
      const double d = (p - (c.array() + 0.5).matrix() * o.cell_m).squaredNorm();
      const auto key = std::make_tuple(static_cast<long>(c.x()), static_cast<long>(c.y()), static_cast<long>(c.z()));
      if (cells.count(key) != 0) continue;
      auto it = scalp_cells.find(key);
      if (it == scalp_cells.end() || d < it->second.first) scalp_cells[key] = {d, v};
    }
  }
  pose::FaceModel m;
  m.spacing_m = static_cast<float>(o.cell_m);
  for (const auto& [key, dv] : cells) {
    const std::size_t v = dv.second;
    m.points.push_back(mean.vertices[v].cast<float>());
    m.normals.push_back(normals[v].cast<float>());
    m.region.push_back(labels[v] == sim::PixelLabel::kFace ? pose::FaceRegion::kFace : pose::FaceRegion::kNeck);
  }
  for (const auto& [key, dv] : scalp_cells) {
    m.points.push_back(mean.vertices[dv.second].cast<float>());
    m.normals.push_back(normals[dv.second].cast<float>());
    m.region.push_back(pose::FaceRegion::kScalp);
  }
  // Principal components over the kept vertices: the eigenvectors of the N x N Gram matrix of
  // the deviations (N heads << 3n coordinates), mode k = X v_k / sqrt(N - 1) (its standard
  // deviation times the unit direction); sign: the largest coordinate positive (deterministic).
  const std::size_t n = cells.size(), n_all = m.points.size();
  const int k_max = std::min({o.modes, o.count - 1, pose::kMaxShapeModes});
  if (k_max > 0) {
    // Each head's deviation from the mean at the cells' vertices, 3 rows per cell.
    const auto deviations = [&](const auto& kept) {
      Eigen::MatrixXd D(3 * kept.size(), o.count);
      std::size_t row = 0;
      for (const auto& [key, dv] : kept) {
        for (int h = 0; h < o.count; ++h) D.block<3, 1>(static_cast<Eigen::Index>(3 * row), h) = heads[static_cast<std::size_t>(h)][dv.second] - mean.vertices[dv.second];
        ++row;
      }
      return D;
    };
    const Eigen::MatrixXd X = deviations(cells), S = deviations(scalp_cells);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(X.transpose() * X);
    m.num_modes = k_max;
    for (int k = 0; k < k_max; ++k) {
      const Eigen::Index c = o.count - 1 - k;  // eigenvalues ascending
      Eigen::VectorXd mode = X * es.eigenvectors().col(c) / std::sqrt(static_cast<double>(o.count - 1));
      Eigen::Index at = 0;
      (void)mode.cwiseAbs().maxCoeff(&at);
      const double sign = mode(at) < 0 ? -1.0 : 1.0;
      mode *= sign;
      const Eigen::VectorXd scalp = sign * S * es.eigenvectors().col(c) / std::sqrt(static_cast<double>(o.count - 1));
      for (std::size_t i = 0; i < n; ++i) m.modes.push_back(mode.segment<3>(static_cast<Eigen::Index>(3 * i)).cast<float>());
      for (std::size_t i = 0; i < n_all - n; ++i) m.modes.push_back(scalp.segment<3>(static_cast<Eigen::Index>(3 * i)).cast<float>());
      std::printf("facemorph pose-model-build: mode %d sd %.2f mm (rms over the points)\n", k + 1,
                  1e3 * mode.norm() / std::sqrt(static_cast<double>(n)));
    }
  }
  if (auto s = write_face_model(o.out, m); !s) return fail(s.error().message, kExitBadInput);
  std::array<int, 4> count{};
  for (const pose::FaceRegion r : m.region) ++count[static_cast<std::size_t>(r)];
  std::printf("facemorph pose-model-build: mean of %d heads, %zu points (%d face, %d neck, %d scalp), %d shape modes -> %s\n",
              o.count, m.points.size(), count[1], count[2], count[3], m.num_modes, o.out.c_str());
  return kExitOk;
}

}  // namespace
}  // namespace pose_model_command

void add_pose_model_command(CLI::App& app, Runner& chosen) {
  using namespace pose_model_command;
  auto o = std::make_shared<PoseModelOptions>();
  CLI::App* sub = app.add_subcommand("pose-model-build", "generic face model (face + neck) for pose and segmentation");
  sub->add_option("--out", o->out, "output file (.fmhm)")->required();
  sub->add_option("--count", o->count, "generator heads averaged")->check(CLI::Range(1, 1000))->capture_default_str();
  sub->add_option("--modes", o->modes, "shape modes kept (principal components; at most count - 1)")
      ->check(CLI::Range(0, pose::kMaxShapeModes))
      ->capture_default_str();
  sub->add_option("--cell-m", o->cell_m, "one point per cube of this size (metres)")->check(CLI::Range(0.001, 0.05))->capture_default_str();
  sub->add_option("--scalp-m", o->scalp_m, "scalp strip kept for the mask above the hairline (metres from the face; 0: none)")
      ->check(CLI::Range(0.0, 0.1))
      ->capture_default_str();
  sub->add_option("--scalp-front-deg", o->scalp_front_deg, "the strip's reach around the head from the front midline (degrees)")
      ->check(CLI::Range(0.0, 180.0))
      ->capture_default_str();
  sub->callback([o, &chosen] { chosen = [o] { return run_pose_model(*o); }; });
}

}  // namespace fm::tools
