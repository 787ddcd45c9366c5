#include "ssm_fixtures.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <tuple>

namespace fm::ssm::test {

TriMesh cut_face_region(const TriMesh& head, const FaceLandmarks& lm, double radius_m, double min_normal_z) {
  std::vector<std::int32_t> remap(head.num_vertices(), -1);
  TriMesh out;
  for (const Face& f : head.faces) {
    const Vec3 a = head.vertices[ix(f[0])], b = head.vertices[ix(f[1])], c = head.vertices[ix(f[2])];
    const Vec3 n = (b - a).cross(c - a).normalized();
    if (((a + b + c) / 3.0 - lm.nose_tip).norm() > radius_m || n.z() < min_normal_z) continue;
    Face g{};
    for (int k = 0; k < 3; ++k) {
      std::int32_t& r = remap[ix(f[static_cast<std::size_t>(k)])];
      if (r < 0) {
        r = static_cast<std::int32_t>(out.vertices.size());
        out.vertices.push_back(head.vertices[ix(f[static_cast<std::size_t>(k)])]);
      }
      g[static_cast<std::size_t>(k)] = r;
    }
    out.faces.push_back(g);
  }
  return out;
}

void add_noise(TriMesh& mesh, double sigma_m, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, sigma_m);
  for (Vec3& v : mesh.vertices) v += Vec3(n(rng), n(rng), n(rng));
}

TriMesh cluster_vertices(const TriMesh& mesh, double cell_m) {
  std::map<std::tuple<std::int64_t, std::int64_t, std::int64_t>, std::int32_t> cell_id;
  std::vector<std::int32_t> of(mesh.num_vertices());
  std::vector<Vec3> sum;
  std::vector<int> count;
  for (std::size_t i = 0; i < mesh.num_vertices(); ++i) {
    const Vec3 c = mesh.vertices[i] / cell_m;
    const auto key = std::make_tuple(static_cast<std::int64_t>(std::floor(c.x())), static_cast<std::int64_t>(std::floor(c.y())),
                                     static_cast<std::int64_t>(std::floor(c.z())));
    auto [it, inserted] = cell_id.try_emplace(key, static_cast<std::int32_t>(sum.size()));
    if (inserted) {
      sum.push_back(Vec3::Zero());
      count.push_back(0);
    }
    of[i] = it->second;
    sum[ix(it->second)] += mesh.vertices[i];
    ++count[ix(it->second)];
  }
  TriMesh out;
  for (std::size_t i = 0; i < sum.size(); ++i) out.vertices.push_back(sum[i] / count[i]);
  std::map<std::array<std::int32_t, 3>, int> seen;
  for (const Face& f : mesh.faces) {
    const Face g{of[ix(f[0])], of[ix(f[1])], of[ix(f[2])]};
    if (g[0] == g[1] || g[1] == g[2] || g[0] == g[2]) continue;
    std::array<std::int32_t, 3> key = g;
    std::sort(key.begin(), key.end());
    if (!seen.emplace(key, 0).second) continue;
    out.faces.push_back(g);
  }
  return out;
}

Eigen::Isometry3d random_pose(std::mt19937& rng, double max_pitch_deg, double max_yaw_deg, double max_shift_m) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double d = std::numbers::pi / 180.0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(u(rng) * max_yaw_deg * d, Vec3::UnitY()) *
                Eigen::AngleAxisd(u(rng) * max_pitch_deg * d, Vec3::UnitX()) *
                Eigen::AngleAxisd(u(rng) * 3.0 * d, Vec3::UnitZ()))
                   .toRotationMatrix();
  T.translation() = Vec3(u(rng), u(rng), u(rng)) * max_shift_m;
  return T;
}

FaceLandmarks transformed(const FaceLandmarks& lm, const Eigen::Isometry3d& T) {
  return {T * lm.left_eye, T * lm.right_eye, T * lm.nose_tip, T * lm.chin};
}

}  // namespace fm::ssm::test
