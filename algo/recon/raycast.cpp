#include "algo/recon/raycast.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "algo/core/assert.h"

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

// If x (grid coordinates: (p - origin) / voxel size) lies in a block without a voxel near a
// surface, the ray parameter where the ray leaves that block; otherwise -1.
float empty_block_exit(const TsdfVolume& vol, const Vec3f& x, const Vec3f& o_grid, const Vec3f& inv_d_grid) noexcept {
  constexpr float kB = static_cast<float>(TsdfVolume::kBlockVoxels);
  const float nb = static_cast<float>(vol.blocks_per_side());
  const Vec3f b = (x / kB).array().floor().matrix();
  if (!(b.x() >= 0.0f && b.y() >= 0.0f && b.z() >= 0.0f && b.x() < nb && b.y() < nb && b.z() < nb)) return -1.0f;
  if (vol.block_near_surface(static_cast<int>(b.x()), static_cast<int>(b.y()), static_cast<int>(b.z()))) return -1.0f;
  float t_exit = std::numeric_limits<float>::max();
  for (int a = 0; a < 3; ++a) {
    if (inv_d_grid[a] == 0.0f) continue;
    const float face = (inv_d_grid[a] > 0.0f ? b[a] + 1.0f : b[a]) * kB;
    t_exit = std::min(t_exit, (face - o_grid[a]) * inv_d_grid[a]);
  }
  return t_exit;
}

bool march(const TsdfVolume& vol, const RaycastParams& p, const Vec3f& o, const Vec3f& d, float t, float t_end,
           Hit& hit) noexcept {
  const float trunc = vol.truncation_m(), vs = vol.voxel_size_m();
  float t_prev = 0.0f, f_prev = 0.0f;
  bool prev_valid = false;
  const float far_step = trunc * p.step_factor;
  // The ray in grid units (t stays in metres): x(t) = o_grid + t * d / vs.
  const Vec3f o_grid = (o - vol.origin()) / vs;
  Vec3f inv_d_grid;
  for (int a = 0; a < 3; ++a) inv_d_grid[a] = std::fabs(d[a]) < 1e-12f ? 0.0f : vs / d[a];
  while (t <= t_end) {
    // Blocks without a voxel near a surface are crossed in one leap, to one voxel before their
    // far face: from there the probe below takes the usual safe step into the next block.
    const float t_exit = empty_block_exit(vol, o_grid + (t / vs) * d, o_grid, inv_d_grid);
    if (t_exit - vs > t) {
      t = t_exit - vs;
      prev_valid = false;
      continue;
    }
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

// Pixels [u0, u1] x [v0, v1] of level li that can see the box [lo, hi] from T_world_cam (the
// projected corners' bounding rectangle; the whole image if the box reaches the camera plane).
PixelBox cube_footprint(const LevelIntrinsics& li, const Pose& T_world_cam, const Vec3f& lo, const Vec3f& hi) noexcept {
  const Pose T_cam_world = T_world_cam.inverse();
  float u_min = std::numeric_limits<float>::max(), u_max = -u_min, v_min = u_min, v_max = -u_min;
  for (int c = 0; c < 8; ++c) {
    const Vec3f w((c & 1) != 0 ? hi.x() : lo.x(), (c & 2) != 0 ? hi.y() : lo.y(), (c & 4) != 0 ? hi.z() : lo.z());
    const Vec3f q = T_cam_world * w;
    if (q.z() <= 1e-3f) return {0, 0, li.width - 1, li.height - 1};
    u_min = std::min(u_min, li.fx * q.x() / q.z() + li.cx);
    u_max = std::max(u_max, li.fx * q.x() / q.z() + li.cx);
    v_min = std::min(v_min, li.fy * q.y() / q.z() + li.cy);
    v_max = std::max(v_max, li.fy * q.y() / q.z() + li.cy);
  }
  const auto clamp_px = [](float x, int n) { return static_cast<int>(std::clamp(x, 0.0f, static_cast<float>(n - 1))); };
  return {clamp_px(std::floor(u_min), li.width), clamp_px(std::floor(v_min), li.height),
          clamp_px(std::ceil(u_max), li.width), clamp_px(std::ceil(v_max), li.height)};
}

void clear_box(PointNormalMap& m, const PixelBox& b) noexcept {
  for (int v = b.v0; v <= b.v1; ++v) {
    for (int u = b.u0; u <= b.u1; ++u) {
      m.vertices[m.index(u, v)] = invalid_vec3f();
      m.normals[m.index(u, v)] = invalid_vec3f();
    }
  }
}

}  // namespace

ModelPyramid::ModelPyramid(const Intrinsics& in, int first) : first_level(first) {
  FM_ASSERT(first >= 0 && first < kPyramidLevels, "invalid first model level");
  for (int l = 0; l < kPyramidLevels; ++l) {
    const auto li = static_cast<std::size_t>(l);
    intr[li] = level_intrinsics(in, l, false);
    if (l >= first) maps[li].resize(intr[li].width, intr[li].height);
  }
}

void raycast(const TsdfVolume& vol, const Pose& T_world_cam, const RaycastParams& p, ModelPyramid& out,
             const RaycastGuide& guide) noexcept {
  const int L = out.first_level;
  const LevelIntrinsics& li = out.intr[static_cast<std::size_t>(L)];
  PointNormalMap& m = out.maps[static_cast<std::size_t>(L)];
  const int w0 = out.intr[0].width;
  FM_ASSERT(guide.tiles == nullptr ||
                (guide.tiles->width() == w0 && guide.tiles->height() == out.intr[0].height &&
                 guide.depth_m.size() == static_cast<std::size_t>(w0) * static_cast<std::size_t>(out.intr[0].height)),
            "raycast guide does not match the model size");
  const Vec3f half_voxel = Vec3f::Constant(0.5f * vol.voxel_size_m());
  const Vec3f lo = vol.origin() + half_voxel, hi = vol.origin() + Vec3f::Constant(vol.side_m()) - half_voxel;
  const Vec3f o = T_world_cam.translation();
  // Only rays through the cube's footprint can hit; the rest of the map stays invalid, so only
  // the previous footprint needs clearing.
  clear_box(m, out.cast_box);
  const PixelBox box = cube_footprint(li, T_world_cam, lo, hi);
  const float lead = 1.5f * vol.truncation_m();  // the band's front (1 truncation) plus noise and motion
  const int kT = DepthTiles::kTilePixels >> L;  // a tile's side in first-level pixels
  int hits = 0;
  for (int v = box.v0; v <= box.v1; ++v) {
    for (int u = box.u0; u <= box.u1; ++u) {
      // With a guide, the depth window where the surface can be: the pixel's own depth, else
      // the range of its tile neighbourhood (silhouettes, dropouts), each widened by the lead.
      // First-level pixel (u, v) is level-0 pixel (2^L u, 2^L v).
      float z_min = 0.0f, z_max = std::numeric_limits<float>::max();
      const std::size_t i = m.index(u, v);
      if (guide.tiles != nullptr) {
        if (!guide.tiles->neighbourhood_bounds(u / kT, v / kT, z_min, z_max)) {
          u = (u / kT + 1) * kT - 1;  // nothing near: skip the rest of this tile's row
          continue;
        }
        const float d0 = guide.depth_m[static_cast<std::size_t>(v << L) * static_cast<std::size_t>(w0) +
                                       static_cast<std::size_t>(u << L)];
        if (d0 > 0.0f) z_min = z_max = d0;
        z_min -= lead;
        z_max += lead;
      }
      const Vec3f ray = li.backproject(u, v, 1.0f);  // z = 1: a point at depth z is at t = z |ray|
      const float ray_len = ray.norm();
      const Vec3f d = (T_world_cam.linear() * ray) / ray_len;
      float t0 = 0, t1 = 0;
      if (!clip_ray(o, d, lo, hi, t0, t1)) continue;
      t0 = std::max(t0, z_min * ray_len);
      t1 = std::min(t1, z_max * ray_len);
      Hit hit;
      if (!march(vol, p, o, d, t0, t1, hit)) continue;
      m.vertices[i] = hit.vertex;
      m.normals[i] = hit.normal;
      ++hits;
    }
  }
  for (int l = L + 1; l < kPyramidLevels; ++l) {
    subsample(out.maps[static_cast<std::size_t>(l - 1)], out.maps[static_cast<std::size_t>(l)]);
  }
  out.T_world_cam = T_world_cam;
  out.cast_box = box;
  out.hits = hits;
}

}  // namespace fm::recon
