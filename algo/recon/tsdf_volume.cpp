#include "algo/recon/tsdf_volume.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "algo/core/assert.h"

namespace fm::recon {

DepthTiles::DepthTiles(int width, int height)
    : width_(width),
      height_(height),
      tiles_x_((width + kTilePixels - 1) / kTilePixels),
      tiles_y_((height + kTilePixels - 1) / kTilePixels) {
  FM_ASSERT(width > 0 && height > 0, "invalid depth tile size");
  const auto n = static_cast<std::size_t>(tiles_x_) * static_cast<std::size_t>(tiles_y_);
  min_.assign(n, std::numeric_limits<float>::infinity());
  max_.assign(n, 0.0f);
  near_min_.assign(n, std::numeric_limits<float>::infinity());
  near_max_.assign(n, 0.0f);
}

void DepthTiles::build(std::span<const float> depth_m) noexcept {
  FM_ASSERT(depth_m.size() == static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_),
            "depth size does not match the tiles");
  std::fill(min_.begin(), min_.end(), std::numeric_limits<float>::infinity());
  std::fill(max_.begin(), max_.end(), 0.0f);
  std::fill(near_min_.begin(), near_min_.end(), std::numeric_limits<float>::infinity());
  std::fill(near_max_.begin(), near_max_.end(), 0.0f);
  for (int v = 0; v < height_; ++v) {
    const float* row = depth_m.data() + static_cast<std::size_t>(v) * static_cast<std::size_t>(width_);
    const std::size_t trow = static_cast<std::size_t>(v / kTilePixels) * static_cast<std::size_t>(tiles_x_);
    for (int u = 0; u < width_; ++u) {
      const float d = row[u];
      if (d <= 0.0f) continue;
      const std::size_t t = trow + static_cast<std::size_t>(u / kTilePixels);
      min_[t] = std::min(min_[t], d);
      max_[t] = std::max(max_[t], d);
    }
  }
  for (int ty = 0; ty < tiles_y_; ++ty) {
    for (int tx = 0; tx < tiles_x_; ++tx) {
      const std::size_t t = static_cast<std::size_t>(ty) * static_cast<std::size_t>(tiles_x_) + static_cast<std::size_t>(tx);
      (void)bounds((tx - 1) * kTilePixels, (ty - 1) * kTilePixels, (tx + 2) * kTilePixels - 1,
                   (ty + 2) * kTilePixels - 1, near_min_[t], near_max_[t]);
    }
  }
}

bool DepthTiles::bounds(int u0, int v0, int u1, int v1, float& d_min, float& d_max) const noexcept {
  u0 = std::max(u0, 0);
  v0 = std::max(v0, 0);
  u1 = std::min(u1, width_ - 1);
  v1 = std::min(v1, height_ - 1);
  if (u0 > u1 || v0 > v1) return false;
  float lo = std::numeric_limits<float>::infinity(), hi = 0.0f;
  for (int ty = v0 / kTilePixels; ty <= v1 / kTilePixels; ++ty) {
    const std::size_t trow = static_cast<std::size_t>(ty) * static_cast<std::size_t>(tiles_x_);
    for (int tx = u0 / kTilePixels; tx <= u1 / kTilePixels; ++tx) {
      lo = std::min(lo, min_[trow + static_cast<std::size_t>(tx)]);
      hi = std::max(hi, max_[trow + static_cast<std::size_t>(tx)]);
    }
  }
  if (!(hi > 0.0f)) return false;
  d_min = lo;
  d_max = hi;
  return true;
}

TsdfVolume::TsdfVolume(const VolumeConfig& cfg)
    : cfg_(cfg), voxel_size_(cfg.voxel_size_m), blocks_((cfg.resolution + kBlockVoxels - 1) / kBlockVoxels) {
  FM_ASSERT(cfg.resolution >= 2 && cfg.voxel_size_m > 0.0f && cfg.truncation_m > 0.0f && cfg.max_weight > 0,
            "invalid volume configuration");
  const auto nb = static_cast<std::size_t>(blocks_);
  voxels_.assign(nb * nb * nb * kBlockVoxels * kBlockVoxels * kBlockVoxels, Voxel{});
  block_flags_.assign(nb * nb * nb, 0);
  place(Vec3f::Zero());
}

void TsdfVolume::reset() noexcept {
  std::fill(voxels_.begin(), voxels_.end(), Voxel{});
  std::fill(block_flags_.begin(), block_flags_.end(), std::uint8_t{0});
}

void TsdfVolume::place(const Vec3f& centre_world) noexcept { origin_ = centre_world - Vec3f::Constant(0.5f * side_m()); }

int TsdfVolume::blocks_near_surface() const noexcept {
  return static_cast<int>(std::count(block_flags_.begin(), block_flags_.end(), std::uint8_t{1}));
}

bool TsdfVolume::box_in_band(int i0, int j0, int k0, int size, const LevelIntrinsics& li, const Pose& T_cam_world,
                             const DepthTiles& tiles) const noexcept {
  // The box of voxels [i0, i0 + size) x ... (whole voxels, so it contains every voxel centre),
  // in the camera frame.
  const int n = cfg_.resolution;
  const Vec3f lo = origin_ + voxel_size_ * Vec3f(static_cast<float>(i0), static_cast<float>(j0), static_cast<float>(k0));
  const Vec3f ext = voxel_size_ * Vec3f(static_cast<float>(std::min(size, n - i0)), static_cast<float>(std::min(size, n - j0)),
                                        static_cast<float>(std::min(size, n - k0)));
  const Vec3f c0 = T_cam_world * lo;
  const Vec3f ex = T_cam_world.linear().col(0) * ext.x(), ey = T_cam_world.linear().col(1) * ext.y(),
              ez = T_cam_world.linear().col(2) * ext.z();
  float z_min = std::numeric_limits<float>::infinity(), z_max = -z_min;
  float u_min = z_min, u_max = -z_min, v_min = z_min, v_max = -z_min;
  for (int c = 0; c < 8; ++c) {
    const Vec3f p = c0 + ((c & 1) != 0 ? ex : Vec3f::Zero()) + ((c & 2) != 0 ? ey : Vec3f::Zero()) +
                    ((c & 4) != 0 ? ez : Vec3f::Zero());
    z_min = std::min(z_min, p.z());
    z_max = std::max(z_max, p.z());
    if (p.z() <= 1e-3f) continue;
    const float u = li.fx * p.x() / p.z() + li.cx, v = li.fy * p.y() / p.z() + li.cy;
    u_min = std::min(u_min, u);
    u_max = std::max(u_max, u);
    v_min = std::min(v_min, v);
    v_max = std::max(v_max, v);
  }
  if (z_max <= 0.0f) return false;   // entirely behind the camera
  if (z_min <= 1e-3f) return true;   // straddles the camera plane: no safe footprint, visit it
  // Voxels use the nearest pixel, round(u); the footprint holds every voxel's pixel.
  const auto px = [](float x) { return static_cast<int>(std::floor(x + 0.5f)); };
  float d_min = 0.0f, d_max = 0.0f;
  if (!tiles.bounds(px(u_min), px(v_min), px(u_max), px(v_max), d_min, d_max)) return false;
  // A voxel at depth z is in the band if d - trunc <= z <= d + trunc for its pixel's d.
  const float trunc = cfg_.truncation_m;
  return z_min <= d_max + trunc && z_max >= d_min - trunc;
}

int TsdfVolume::integrate(std::span<const float> depth_m, const LevelIntrinsics& li, const Pose& T_world_cam,
                          DepthTiles& tiles) noexcept {
  FM_ASSERT(depth_m.size() == static_cast<std::size_t>(li.width) * static_cast<std::size_t>(li.height) &&
                tiles.width() == li.width && tiles.height() == li.height,
            "depth size does not match the intrinsics");
  tiles.build(depth_m);
  const Pose T_cam_world = T_world_cam.inverse();
  const int b = kBlockVoxels, n = cfg_.resolution;
  int updated = 0;
  std::size_t flag = 0;
  blocks_visited_ = 0;
  for (int bk = 0; bk < blocks_; ++bk) {
    for (int bj = 0; bj < blocks_; ++bj) {
      for (int bi = 0; bi < blocks_; ++bi, ++flag) {
        if (!box_in_band(bi * b, bj * b, bk * b, b, li, T_cam_world, tiles)) continue;
        ++blocks_visited_;
        // The block's eight sub-blocks are culled the same way: the band is thin (two
        // truncations) against a block's diagonal, so about half of a visited block goes.
        bool near = false;
        constexpr int h = kBlockVoxels / 2;
        for (int sub = 0; sub < 8; ++sub) {
          const int i0 = bi * b + ((sub & 1) != 0 ? h : 0), j0 = bj * b + ((sub & 2) != 0 ? h : 0),
                    k0 = bk * b + ((sub & 4) != 0 ? h : 0);
          if (i0 >= n || j0 >= n || k0 >= n || !box_in_band(i0, j0, k0, h, li, T_cam_world, tiles)) continue;
          const int i1 = std::min(n, i0 + h);
          for (int k = k0; k < std::min(n, k0 + h); ++k) {
            for (int j = j0; j < std::min(n, j0 + h); ++j) {
              near = integrate_row(i0, i1, j, k, depth_m, li, T_cam_world, updated) || near;
            }
          }
        }
        if (near) block_flags_[flag] = 1;
      }
    }
  }
  return updated;
}

bool TsdfVolume::integrate_row(int i0, int i1, int j, int k, std::span<const float> depth_m, const LevelIntrinsics& li,
                               const Pose& T_cam_world, int& updated) noexcept {
  const Vec3f step = T_cam_world.linear().col(0) * voxel_size_;
  Vec3f p = T_cam_world * voxel_centre(i0, j, k);
  Voxel* row = &voxels_[index(i0, j, k)];  // i0..i1-1 lie in one block: contiguous
  const float wmax = static_cast<float>(li.width) - 0.5f, hmax = static_cast<float>(li.height) - 0.5f;
  bool near = false;
  for (int i = i0; i < i1; ++i, p += step) {
    if (p.z() <= 0.0f) continue;
    const float inv_z = 1.0f / p.z();
    const float uf = li.fx * p.x() * inv_z + li.cx, vf = li.fy * p.y() * inv_z + li.cy;
    if (!(uf >= -0.5f && vf >= -0.5f && uf < wmax && vf < hmax)) continue;
    const auto u = static_cast<std::size_t>(uf + 0.5f), v = static_cast<std::size_t>(vf + 0.5f);
    const float d = depth_m[v * static_cast<std::size_t>(li.width) + u];
    if (d <= 0.0f) continue;
    Voxel& vox = row[i - i0];
    if (update_voxel(vox, d - p.z(), cfg_.truncation_m, cfg_.max_weight)) {
      ++updated;
      near = near || vox.tsdf < std::numeric_limits<std::int16_t>::max();
    }
  }
  return near;
}

bool TsdfVolume::cell(const Vec3f& p_world, std::uint16_t min_weight, std::array<float, 8>& c, Vec3f& frac) const noexcept {
  const Vec3f g = (p_world - origin_) / voxel_size_ - Vec3f::Constant(0.5f);
  const float fx = std::floor(g.x()), fy = std::floor(g.y()), fz = std::floor(g.z());
  const float lim = static_cast<float>(cfg_.resolution - 1);
  if (!(fx >= 0.0f && fy >= 0.0f && fz >= 0.0f && fx < lim && fy < lim && fz < lim)) return false;
  const int i = static_cast<int>(fx), j = static_cast<int>(fy), k = static_cast<int>(fz);
  frac = Vec3f(g.x() - fx, g.y() - fy, g.z() - fz);
  const std::array<const Voxel*, 8> v{&voxels_[index(i, j, k)],         &voxels_[index(i + 1, j, k)],
                                      &voxels_[index(i, j + 1, k)],     &voxels_[index(i + 1, j + 1, k)],
                                      &voxels_[index(i, j, k + 1)],     &voxels_[index(i + 1, j, k + 1)],
                                      &voxels_[index(i, j + 1, k + 1)], &voxels_[index(i + 1, j + 1, k + 1)]};
  for (std::size_t q = 0; q < 8; ++q) {
    if (v[q]->weight < min_weight) return false;
    c[q] = voxel_tsdf(*v[q]);
  }
  return true;
}

bool TsdfVolume::sample(const Vec3f& p_world, float& tsdf, std::uint16_t min_weight) const noexcept {
  std::array<float, 8> c;
  Vec3f a;
  if (!cell(p_world, min_weight, c, a)) return false;
  const auto lerp = [](float x0, float x1, float t) { return x0 + (x1 - x0) * t; };
  const float x00 = lerp(c[0], c[1], a.x()), x10 = lerp(c[2], c[3], a.x());
  const float x01 = lerp(c[4], c[5], a.x()), x11 = lerp(c[6], c[7], a.x());
  tsdf = lerp(lerp(x00, x10, a.y()), lerp(x01, x11, a.y()), a.z());
  return true;
}

const Voxel* TsdfVolume::nearest(const Vec3f& p_world) const noexcept {
  const Vec3f g = (p_world - origin_) / voxel_size_;
  const float n = static_cast<float>(cfg_.resolution);
  if (!(g.x() >= 0.0f && g.y() >= 0.0f && g.z() >= 0.0f && g.x() < n && g.y() < n && g.z() < n)) return nullptr;
  return &voxels_[index(static_cast<int>(g.x()), static_cast<int>(g.y()), static_cast<int>(g.z()))];
}

bool TsdfVolume::gradient(const Vec3f& p_world, Vec3f& grad) const noexcept {
  for (int a = 0; a < 3; ++a) {
    Vec3f d = Vec3f::Zero();
    d[a] = voxel_size_;
    float fp = 0, fm = 0;
    if (!sample(p_world + d, fp) || !sample(p_world - d, fm)) return false;
    grad[a] = fp - fm;
  }
  return true;
}

}  // namespace fm::recon
