#include "sim/acquisition.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "algo/core/assert.h"
#include "sim/head_generator.h"
#include "sim/random.h"
#include "sim/scene_props.h"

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

// Smooth seeded noise of a point (metres): a sum of plane waves with wavelengths of 3-6 cm,
// normalised to a standard deviation of about 1.
class SmoothNoise {
 public:
  explicit SmoothNoise(std::uint64_t seed) {
    SimRandom rng(seed);
    for (std::size_t i = 0; i < kWaves; ++i) {
      const double zc = rng.uniform(-1.0, 1.0), a = rng.uniform(0.0, 2.0 * std::numbers::pi);
      const double r = std::sqrt(1.0 - zc * zc), k = 2.0 * std::numbers::pi / rng.uniform(0.03, 0.06);
      wave_[i] = k * Vec3(r * std::cos(a), r * std::sin(a), zc);
      phase_[i] = rng.uniform(0.0, 2.0 * std::numbers::pi);
    }
  }
  double operator()(const Vec3& p) const {
    double sum = 0.0;
    for (std::size_t i = 0; i < kWaves; ++i) sum += std::sin(wave_[i].dot(p) + phase_[i]);
    return sum / std::sqrt(0.5 * kWaves);
  }

 private:
  static constexpr std::size_t kWaves = 6;
  std::array<Vec3, kWaves> wave_{};
  std::array<double, kWaves> phase_{};
};

// The region of a face: the one most of its vertices have (the first vertex's if all differ).
PixelLabel face_region(std::span<const PixelLabel> region, const Face& f) {
  const PixelLabel a = region[ix(f[0])], b = region[ix(f[1])], c = region[ix(f[2])];
  return (b == c && a != b) ? b : a;
}

std::vector<Vec3> vertex_normals(const TriMesh& m) {
  std::vector<Vec3> n(m.num_vertices(), Vec3::Zero());
  for (const Face& f : m.faces) {
    const Vec3 fn = (m.vertices[ix(f[1])] - m.vertices[ix(f[0])]).cross(m.vertices[ix(f[2])] - m.vertices[ix(f[0])]);
    for (const VertexId v : f) n[ix(v)] += fn;
  }
  for (Vec3& x : n) x.normalize();
  return n;
}

constexpr double kHandInFront_m = 0.22;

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
  FM_ASSERT(p.clutter.empty_frames >= 0 && p.clutter.empty_frames < n, "make_trajectory: no frame shows the person");
  FM_ASSERT(p.turn_speed > 0.0, "make_trajectory: turn_speed must be positive");
  const int empty = p.clutter.empty_frames, real = n - empty;
  for (int i = 0; i < n; ++i) {
    const double t = i / p.fps;
    // turn_speed full left-right cycles over the frames that show the person; an empty frame
    // takes the first real frame's pose.
    const int j = std::max(i - empty, 0);
    const double s = static_cast<double>(j) / real * p.turn_speed + p.start_phase;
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
                                 const KinectParams& kinect, const HeadExtras& extras)
    : head_(head), acq_(acq), traj_(make_trajectory(acq, lm)), head_cam_(head.num_vertices()), sim_(kinect) {
  // Rigid with the head above the chin, still below the shoulders' top, blended on the neck.
  const double y_head = lm.chin.y() - 0.02, y_torso = lm.chin.y() - 0.11;
  weight_.resize(head.num_vertices());
  for (std::size_t v = 0; v < head.num_vertices(); ++v) weight_[v] = smoothstep(y_torso, y_head, head.vertices[v].y());
  const std::span<const PixelLabel> region = template_vertex_regions();
  const bool generated = region.size() == head.num_vertices();
  head_face_labels_.reserve(head.faces.size());
  for (const Face& f : head.faces) head_face_labels_.push_back(generated ? face_region(region, f) : PixelLabel::kFace);
  if (acq.clutter.hair && generated) build_hair(lm);
  if (!extras.hair_face.empty()) {
    FM_ASSERT(extras.hair_face.size() == head.faces.size(), "SessionRenderer: one hair flag per head face");
    for (std::size_t f = 0; f < head.faces.size(); ++f) {
      (extras.hair_face[f] ? beard_faces_ : skin_faces_).push_back(head.faces[f]);
      (extras.hair_face[f] ? beard_labels_ : skin_labels_).push_back(head_face_labels_[f]);
    }
  }
  if (!extras.worn.faces.empty()) {
    worn_.mesh = extras.worn;
    worn_.cam.resize(worn_.mesh.num_vertices());
  }
  build_props(lm);
  if (acq.wall) {
    const double z = lm.nose_tip.z() - acq.wall_behind_m, h = std::max(1.5, 1.2 * acq.wall_behind_m);
    const std::array<Vec3, 4> corners{Vec3(-h, -h, z), Vec3(h, -h, z), Vec3(h, h, z), Vec3(-h, h, z)};
    for (const Vec3& c : corners) wall_cam_.push_back(traj_.T_cam_world * c);
    wall_faces_ = {Face{0, 1, 2}, Face{0, 2, 3}};
  }
}

void SessionRenderer::build_hair(const FaceLandmarks& lm) {
  const std::span<const PixelLabel> region = template_vertex_regions();
  const std::vector<Vec3> normal = vertex_normals(head_);
  const SmoothNoise thickness(mix_seed(acq_.seed, 0x4a11)), gaps(mix_seed(acq_.seed, 0x4a12));
  hair_rest_.assign(head_.num_vertices(), Vec3::Zero());
  for (std::size_t v = 0; v < head_.num_vertices(); ++v) {
    if (region[v] != PixelLabel::kHair) continue;
    const Vec3 p = head_.vertices[v] - lm.nose_tip;
    hair_rest_[v] = head_.vertices[v] + (0.003 + 0.012 * smoothstep(-1.5, 1.5, thickness(p))) * normal[v];
    hair_vertices_.push_back(static_cast<VertexId>(v));
  }
  for (const Face& f : head_.faces) {
    if (region[ix(f[0])] != PixelLabel::kHair || region[ix(f[1])] != PixelLabel::kHair ||
        region[ix(f[2])] != PixelLabel::kHair) {
      continue;
    }
    const Vec3 centre = (head_.vertices[ix(f[0])] + head_.vertices[ix(f[1])] + head_.vertices[ix(f[2])]) / 3.0;
    if (gaps(centre - lm.nose_tip) < -1.1) continue;  // a missing patch (about an eighth of the cap)
    hair_faces_.push_back(f);
  }
  hair_cam_.assign(head_.num_vertices(), Vec3::Zero());
}

void SessionRenderer::build_props(const FaceLandmarks& lm) {
  const ClutterParams& c = acq_.clutter;
  if (c.chair) {
    // Its front 3 cm behind the back of the shoulders, its top at the shoulders' height.
    double back_z = lm.chin.z();
    for (const Vec3& p : head_.vertices) {
      if (p.y() < lm.chin.y() - 0.06) back_z = std::min(back_z, p.z());
    }
    const Vec3 size(0.45, 0.5, 0.1);
    chair_.mesh = make_box(size);
    T_world_chair_ = Eigen::Isometry3d(
        Eigen::Translation3d(0.0, lm.chin.y() - 0.09 - 0.5 * size.y(), back_z - 0.03 - 0.5 * size.z()));
    chair_.cam.resize(chair_.mesh.num_vertices());
    pose_prop(chair_, T_world_chair_);
  }
  SimRandom rng(mix_seed(acq_.seed, 0x0e2));
  if (c.second_person) {
    HeadParams other;
    other.sex = rng.uniform() < 0.5 ? Sex::kFemale : Sex::kMale;
    other.identity_seed = static_cast<std::uint32_t>(mix_seed(acq_.seed, 0x0e3) & 0xffffffffu);
    other.fat = rng.uniform(0.0, 1.0);
    other_.mesh = generate_head(other).mesh;
    other_.cam.resize(other_.mesh.num_vertices());
    const double side = rng.uniform() < 0.5 ? -1.0 : 1.0;
    other_offset_ = Vec3(side * 0.4, -0.03, -0.9);
    other_phase_ = rng.uniform(0.0, 2.0 * std::numbers::pi);
  }
  if (c.hand_first >= 0) {
    FM_ASSERT(c.hand_last >= c.hand_first, "SessionRenderer: hand frames out of order");
    hand_.mesh = make_ellipsoid(Vec3(0.045, 0.09, 0.015), 16, 24);
    hand_.cam.resize(hand_.mesh.num_vertices());
    // Across the image at the face's height, in front of the face at rest.
    hand_start_ = lm.nose_tip + Vec3(-0.2, 0.0, kHandInFront_m);
    hand_end_ = lm.nose_tip + Vec3(0.2, 0.0, kHandInFront_m);
  }
}

void SessionRenderer::pose_prop(Prop& prop, const Eigen::Isometry3d& T_world_prop) {
  const Eigen::Isometry3d T = traj_.T_cam_world * T_world_prop;
  for (std::size_t v = 0; v < prop.mesh.num_vertices(); ++v) prop.cam[v] = T * prop.mesh.vertices[v];
}

void SessionRenderer::pose_head(int frame) {
  const Eigen::Isometry3d& T = traj_.T_world_head[static_cast<std::size_t>(frame)];
  for (std::size_t v = 0; v < head_.num_vertices(); ++v) {
    const Vec3& p = head_.vertices[v];
    const Vec3 world = weight_[v] * (T * p) + (1.0 - weight_[v]) * p;
    head_cam_[v] = traj_.T_cam_world * world;
  }
  for (const VertexId vi : hair_vertices_) {
    const auto v = ix(vi);
    const Vec3& p = hair_rest_[v];
    hair_cam_[v] = traj_.T_cam_world * (weight_[v] * (T * p) + (1.0 - weight_[v]) * p);
  }
}

void SessionRenderer::render(int frame, std::span<std::uint16_t> raw) {
  const ClutterParams& c = acq_.clutter;
  std::array<SceneMesh, 8> scene{};
  std::size_t n = 0;
  if (c.person_in(frame)) {
    pose_head(frame);
    if (beard_faces_.empty()) {
      scene[n++] = SceneMesh{head_cam_, head_.faces, {head_face_labels_, PixelLabel::kFace}, SurfaceMaterial::kSkin};
    } else {
      scene[n++] = SceneMesh{head_cam_, skin_faces_, {skin_labels_, PixelLabel::kFace}, SurfaceMaterial::kSkin};
      scene[n++] = SceneMesh{head_cam_, beard_faces_, {beard_labels_, PixelLabel::kFace}, SurfaceMaterial::kHair};
    }
    if (!worn_.cam.empty()) {
      pose_prop(worn_, Eigen::Isometry3d(traj_.T_world_head[static_cast<std::size_t>(frame)]));
      scene[n++] = SceneMesh{worn_.cam, worn_.mesh.faces, {{}, PixelLabel::kOther}, SurfaceMaterial::kSkin};
    }
  }
  if (!wall_faces_.empty()) scene[n++] = SceneMesh{wall_cam_, wall_faces_, {{}, PixelLabel::kBackground}, SurfaceMaterial::kSkin};
  if (c.person_in(frame) && !hair_faces_.empty()) {
    scene[n++] = SceneMesh{hair_cam_, hair_faces_, {{}, PixelLabel::kHair}, SurfaceMaterial::kHair};
  }
  if (!chair_.cam.empty()) scene[n++] = SceneMesh{chair_.cam, chair_.mesh.faces, {{}, PixelLabel::kOther}, SurfaceMaterial::kSkin};
  if (!other_.cam.empty()) {
    // Slowly turning (+-20 deg over 8 s) where it stands.
    const double yaw = 20.0 * kDeg * std::sin(2.0 * std::numbers::pi * traj_.time_s[static_cast<std::size_t>(frame)] / 8.0 + other_phase_);
    pose_prop(other_, Eigen::Translation3d(other_offset_) * Eigen::AngleAxisd(yaw, Vec3::UnitY()));
    scene[n++] = SceneMesh{other_.cam, other_.mesh.faces, {{}, PixelLabel::kOther}, SurfaceMaterial::kSkin};
  }
  if (!hand_.cam.empty() && c.hand_in(frame)) {
    const double t = c.hand_last > c.hand_first
                         ? static_cast<double>(frame - c.hand_first) / (c.hand_last - c.hand_first)
                         : 0.5;
    pose_prop(hand_, Eigen::Isometry3d(Eigen::Translation3d(hand_start_ + t * (hand_end_ - hand_start_))));
    scene[n++] = SceneMesh{hand_.cam, hand_.mesh.faces, {{}, PixelLabel::kOther}, SurfaceMaterial::kSkin};
  }
  sim_.render(std::span<const SceneMesh>(scene.data(), n), mix_seed(acq_.seed, static_cast<std::uint64_t>(frame)),
              raw);
}

}  // namespace fm::sim
