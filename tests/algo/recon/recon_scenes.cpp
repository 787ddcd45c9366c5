#include "recon_scenes.h"

#include <cmath>

namespace fm::recon::test {

std::vector<float> plane_depth(const LevelIntrinsics& li, float z_m) {
  return std::vector<float>(static_cast<std::size_t>(li.width * li.height), z_m);
}

std::vector<float> sphere_depth(const LevelIntrinsics& li, const Vec3f& c, float r) {
  std::vector<float> d(static_cast<std::size_t>(li.width * li.height), 0.0f);
  for (int v = 0; v < li.height; ++v) {
    for (int u = 0; u < li.width; ++u) {
      const Vec3f ray = li.backproject(u, v, 1.0f);  // z = 1: the hit is t * ray, depth t
      const float a = ray.squaredNorm(), b = -2.0f * ray.dot(c), cc = c.squaredNorm() - r * r;
      const float disc = b * b - 4.0f * a * cc;
      if (disc < 0.0f) continue;
      d[static_cast<std::size_t>(v * li.width + u)] = (-b - std::sqrt(disc)) / (2.0f * a);
    }
  }
  return d;
}

std::vector<std::uint16_t> plane_raw(const Intrinsics& intr, double z_m) {
  const auto raw = static_cast<std::uint16_t>(std::lround(kinect_metres_to_raw(z_m)));
  return std::vector<std::uint16_t>(static_cast<std::size_t>(intr.width * intr.height), raw);
}

const sim::SimpleHead& test_head() {
  static const sim::SimpleHead head = sim::make_simple_head(sim::SimpleHeadParams{1.0, 160, 180, 0.0});
  return head;
}

Eigen::Isometry3d first_T_cam_head() {
  const sim::Trajectory tr = sim::make_trajectory(sim::AcquisitionParams{}, test_head().landmarks);
  return tr.T_cam_world;
}

std::vector<std::uint16_t> render_head(const Eigen::Isometry3d& T_cam_head, sim::NoiseModel noise, std::uint64_t seed) {
  const sim::SimpleHead& head = test_head();
  std::vector<Vec3> v(head.mesh.vertices.size());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = T_cam_head * head.mesh.vertices[i];
  sim::KinectParams kp;
  kp.noise = noise;
  sim::KinectSimulator sim(kp);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(kp.intrinsics.width * kp.intrinsics.height));
  const sim::SceneMesh scene{v, head.mesh.faces};
  sim.render(std::span<const sim::SceneMesh>(&scene, 1), seed, raw);
  return raw;
}

Session render_session(const sim::AcquisitionParams& acq, sim::NoiseModel noise) {
  sim::KinectParams kp;
  kp.noise = noise;
  sim::SessionRenderer r(test_head().mesh, test_head().landmarks, acq, kp);
  Session s;
  for (int f = 0; f < r.num_frames(); ++f) {
    s.frames.emplace_back(static_cast<std::size_t>(kp.intrinsics.width * kp.intrinsics.height));
    r.render(f, s.frames.back());
    s.T_cam_head.push_back(r.trajectory().T_cam_head(static_cast<std::size_t>(f)));
  }
  return s;
}

Eigen::Isometry3d true_T_world_cam(const Session& s, std::size_t k) { return s.T_cam_head[0] * s.T_cam_head[k].inverse(); }

ReconstructorConfig small_config() {
  ReconstructorConfig c;
  c.volume.resolution = 110;
  c.volume.voxel_size_m = 0.003f;
  c.volume.truncation_m = 0.012f;
  return c;
}

}  // namespace fm::recon::test
