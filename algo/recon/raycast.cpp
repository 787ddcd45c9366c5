#include "algo/recon/raycast.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace fm::recon {
namespace {

// Ray parameter interval inside the axis-aligned box [lo, hi]; false if missed.
bool clip_ray(const Vec3f& o, const Vec3f& d, const Vec3f& lo, const Vec3f& hi, float& t0, float& t1) noexcept {
  t0 = 0.0f;
  t1 = std::numeric_limits<float>::max();
  for (int a = 0; a < 3; ++a) {
    if (std::fabs(d[a]) < 1e-12f) {
      if (o[a] < lo[a] || o[a] > hi[a]) return false;
      continue;
    }
    float ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 < t1;
}

struct Hit {
  Vec3f vertex, normal;
};

bool march(const TsdfVolume& vol, const RaycastParams& p, const Vec3f& o, const Vec3f& d, float t, float t_end,
           Hit& hit) noexcept {
  const float trunc = vol.truncation_m(), vs = vol.voxel_size_m();
  float t_prev = 0.0f, f_prev = 0.0f;
  bool prev_valid = false;
  const float far_step = trunc * p.step_factor;
  while (t <= t_end) {
    // Cheap probe first: empty or unseen space is skipped without the trilinear sample. After a
    // saturated voxel (centre >= trunc in front, so the point >= trunc - 0.87 voxel) the step is
    // one voxel shorter, so the next sample is still in front of the surface.
    const Voxel* probe = vol.nearest(o + t * d);
    if (probe == nullptr || probe->weight < p.min_weight || probe->tsdf == std::numeric_limits<std::int16_t>::max()) {
      const bool saturated = probe != nullptr && probe->weight >= p.min_weight;
      t += saturated ? std::max(vs, far_step - vs) : far_step;
      prev_valid = false;
      continue;
    }
    float f = 0.0f;
    const bool valid = vol.sample(o + t * d, f, p.min_weight);
    if (valid && prev_valid && f_prev > 0.0f && f <= 0.0f) {
      const float th = t_prev + (t - t_prev) * zero_crossing_fraction(f_prev, f);
      hit.vertex = o + th * d;
      Vec3f g;
      if (!vol.gradient(hit.vertex, g) || g.squaredNorm() <= 0.0f) return false;
      hit.normal = g.normalized();
      return true;
    }
    if (valid && prev_valid && f_prev < 0.0f && f > 0.0f) return false;  // back face
    const float step = valid ? std::max(vs, std::min(f, 1.0f) * far_step) : far_step;
    t_prev = t;
    f_prev = f;
    prev_valid = valid;
    t += step;
  }
  return false;
}

void subsample(const PointNormalMap& in, PointNormalMap& out) noexcept {
  for (int v = 0; v < out.height; ++v) {
    for (int u = 0; u < out.width; ++u) {
      const std::size_t src = in.index(2 * u, 2 * v), dst = out.index(u, v);
      out.vertices[dst] = in.vertices[src];
      out.normals[dst] = in.normals[src];
    }
  }
}

}  // namespace

ModelPyramid::ModelPyramid(const Intrinsics& in) {
  for (int l = 0; l < kPyramidLevels; ++l) {
    const auto li = static_cast<std::size_t>(l);
    intr[li] = level_intrinsics(in, l, false);
    maps[li].resize(intr[li].width, intr[li].height);
  }
}

void raycast(const TsdfVolume& vol, const Pose& T_world_cam, const RaycastParams& p, ModelPyramid& out) noexcept {
  const LevelIntrinsics& li = out.intr[0];
  PointNormalMap& m = out.maps[0];
  const Vec3f half_voxel = Vec3f::Constant(0.5f * vol.voxel_size_m());
  const Vec3f lo = vol.origin() + half_voxel, hi = vol.origin() + Vec3f::Constant(vol.side_m()) - half_voxel;
  const Vec3f o = T_world_cam.translation();
  int hits = 0;
  for (int v = 0; v < li.height; ++v) {
    for (int u = 0; u < li.width; ++u) {
      const std::size_t i = m.index(u, v);
      m.vertices[i] = invalid_vec3f();
      m.normals[i] = invalid_vec3f();
      const Vec3f d = (T_world_cam.linear() * li.backproject(u, v, 1.0f)).normalized();
      float t0 = 0, t1 = 0;
      if (!clip_ray(o, d, lo, hi, t0, t1)) continue;
      Hit hit;
      if (!march(vol, p, o, d, t0, t1, hit)) continue;
      m.vertices[i] = hit.vertex;
      m.normals[i] = hit.normal;
      ++hits;
    }
  }
  for (int l = 1; l < kPyramidLevels; ++l) {
    subsample(out.maps[static_cast<std::size_t>(l - 1)], out.maps[static_cast<std::size_t>(l)]);
  }
  out.T_world_cam = T_world_cam;
  out.hits = hits;
}

}  // namespace fm::recon
