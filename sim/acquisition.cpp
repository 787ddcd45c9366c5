#include "sim/acquisition.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "sim/random.h"

namespace fm::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// A camera at `eye` looking at `target`, image y pointing down (world +y is up).
Eigen::Isometry3d look_at(const Vec3& eye, const Vec3& target) {
  const Vec3 f = (target - eye).normalized();
  const Vec3 down(0.0, -1.0, 0.0);
  const Vec3 y = (down - down.dot(f) * f).normalized();
  const Vec3 x = y.cross(f);
  Eigen::Matrix3d R;
  R.row(0) = x.transpose();
  R.row(1) = y.transpose();
  R.row(2) = f.transpose();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = -R * eye;
  return T;
}

double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

}  // namespace

Trajectory make_trajectory(const AcquisitionParams& p, const FaceLandmarks& lm) {
  Trajectory tr;
  const Vec3 eye = lm.nose_tip + Vec3(0.0, -p.sensor_below_m, p.distance_m);
  tr.T_cam_world = look_at(eye, lm.nose_tip + Vec3(0.0, -0.02, -0.05));
  // The head turns about the top of the neck, behind and below the face.
  const Vec3 pivot(0.0, lm.chin.y() - 0.01, lm.chin.z() - 0.10);
  SimRandom rng(mix_seed(p.seed, 0xacc));
  const double phase_pitch = rng.uniform(0.0, 2.0 * std::numbers::pi);
  const double phase_roll = rng.uniform(0.0, 2.0 * std::numbers::pi);
  const double phase_sway = rng.uniform(0.0, 2.0 * std::numbers::pi);
  const int n = std::max(p.frames, 1);
  for (int i = 0; i < n; ++i) {
    const double t = i / p.fps;
    const double s = static_cast<double>(i) / n + p.start_phase;  // one full left-right cycle over the session
    const double yaw = p.yaw_deg * kDeg * std::sin(2.0 * std::numbers::pi * s);
    const double pitch = p.pitch_deg * kDeg * std::sin(4.0 * std::numbers::pi * s + phase_pitch);
    const double roll = p.roll_deg * kDeg * std::sin(2.0 * std::numbers::pi * s + phase_roll);
    const Vec3 sway = p.sway_m * Vec3(std::sin(2.0 * std::numbers::pi * s + phase_sway),
                                      0.3 * std::sin(4.0 * std::numbers::pi * s + phase_sway), 0.0);
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw, Vec3::UnitY()) * Eigen::AngleAxisd(pitch, Vec3::UnitX()) *
                               Eigen::AngleAxisd(roll, Vec3::UnitZ()))
                                  .toRotationMatrix();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R;
    T.translation() = pivot - R * pivot + sway;
    tr.T_world_head.push_back(T);
    tr.time_s.push_back(t);
  }
  return tr;
}

SessionRenderer::SessionRenderer(const TriMesh& head, const FaceLandmarks& lm, const AcquisitionParams& acq,
                                 const KinectParams& kinect)
    : head_(head), acq_(acq), traj_(make_trajectory(acq, lm)), head_cam_(head.num_vertices()), sim_(kinect) {
  // Rigid with the head above the chin, still below the shoulders' top, blended on the neck.
  const double y_head = lm.chin.y() - 0.02, y_torso = lm.chin.y() - 0.11;
  weight_.resize(head.num_vertices());
  for (std::size_t v = 0; v < head.num_vertices(); ++v) weight_[v] = smoothstep(y_torso, y_head, head.vertices[v].y());
  if (acq.wall) {
    const double z = lm.nose_tip.z() - 0.75, h = 1.5;
    const std::array<Vec3, 4> corners{Vec3(-h, -h, z), Vec3(h, -h, z), Vec3(h, h, z), Vec3(-h, h, z)};
    for (const Vec3& c : corners) wall_cam_.push_back(traj_.T_cam_world * c);
    wall_faces_ = {Face{0, 1, 2}, Face{0, 2, 3}};
  }
}

void SessionRenderer::pose_head(int frame) {
  const Eigen::Isometry3d& T = traj_.T_world_head[static_cast<std::size_t>(frame)];
  for (std::size_t v = 0; v < head_.num_vertices(); ++v) {
    const Vec3& p = head_.vertices[v];
    const Vec3 world = weight_[v] * (T * p) + (1.0 - weight_[v]) * p;
    head_cam_[v] = traj_.T_cam_world * world;
  }
}

void SessionRenderer::render(int frame, std::span<std::uint16_t> raw) {
  pose_head(frame);
  std::array<SceneMesh, 2> scene{SceneMesh{head_cam_, head_.faces}, SceneMesh{wall_cam_, wall_faces_}};
  const std::size_t n = wall_faces_.empty() ? 1 : 2;
  sim_.render(std::span<const SceneMesh>(scene.data(), n), mix_seed(acq_.seed, static_cast<std::uint64_t>(frame)),
              raw);
}

}  // namespace fm::sim
