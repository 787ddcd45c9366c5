#include "algo/recon/tsdf_volume.h"

#include <array>
#include <cmath>

#include "algo/core/assert.h"

namespace fm::recon {

TsdfVolume::TsdfVolume(const VolumeConfig& cfg) : cfg_(cfg), voxel_size_(cfg.voxel_size_m) {
  FM_ASSERT(cfg.resolution >= 2 && cfg.voxel_size_m > 0.0f && cfg.truncation_m > 0.0f && cfg.max_weight > 0,
            "invalid volume configuration");
  const auto n = static_cast<std::size_t>(cfg.resolution);
  voxels_.assign(n * n * n, Voxel{});
  place(Vec3f::Zero());
}

void TsdfVolume::reset() noexcept {
  for (Voxel& v : voxels_) v = Voxel{};
}

void TsdfVolume::place(const Vec3f& centre_world) noexcept { origin_ = centre_world - Vec3f::Constant(0.5f * side_m()); }

int TsdfVolume::integrate(std::span<const float> depth_m, const LevelIntrinsics& li, const Pose& T_world_cam) noexcept {
  FM_ASSERT(depth_m.size() == static_cast<std::size_t>(li.width) * static_cast<std::size_t>(li.height),
            "depth size does not match the intrinsics");
  const Pose T_cam_world = T_world_cam.inverse();
  int updated = 0;
  for (int k = 0; k < cfg_.resolution; ++k) {
    for (int j = 0; j < cfg_.resolution; ++j) integrate_row(j, k, depth_m, li, T_cam_world, updated);
  }
  return updated;
}

void TsdfVolume::integrate_row(int j, int k, std::span<const float> depth_m, const LevelIntrinsics& li,
                               const Pose& T_cam_world, int& updated) noexcept {
  const Vec3f step = T_cam_world.linear().col(0) * voxel_size_;
  Vec3f p = T_cam_world * voxel_centre(0, j, k);
  Voxel* row = &voxels_[index(0, j, k)];
  const float wmax = static_cast<float>(li.width) - 0.5f, hmax = static_cast<float>(li.height) - 0.5f;
  for (int i = 0; i < cfg_.resolution; ++i, p += step) {
    if (p.z() <= 0.0f) continue;
    const float inv_z = 1.0f / p.z();
    const float uf = li.fx * p.x() * inv_z + li.cx, vf = li.fy * p.y() * inv_z + li.cy;
    if (!(uf >= -0.5f && vf >= -0.5f && uf < wmax && vf < hmax)) continue;
    const auto u = static_cast<std::size_t>(uf + 0.5f), v = static_cast<std::size_t>(vf + 0.5f);
    const float d = depth_m[v * static_cast<std::size_t>(li.width) + u];
    if (d <= 0.0f) continue;
    if (update_voxel(row[i], d - p.z(), cfg_.truncation_m, cfg_.max_weight)) ++updated;
  }
}

bool TsdfVolume::sample(const Vec3f& p_world, float& tsdf, std::uint16_t min_weight) const noexcept {
  const Vec3f g = (p_world - origin_) / voxel_size_ - Vec3f::Constant(0.5f);
  const float fx = std::floor(g.x()), fy = std::floor(g.y()), fz = std::floor(g.z());
  const float lim = static_cast<float>(cfg_.resolution - 1);
  if (!(fx >= 0.0f && fy >= 0.0f && fz >= 0.0f && fx < lim && fy < lim && fz < lim)) return false;
  const int i = static_cast<int>(fx), j = static_cast<int>(fy), k = static_cast<int>(fz);
  const float ax = g.x() - fx, ay = g.y() - fy, az = g.z() - fz;
  const auto n = static_cast<std::size_t>(cfg_.resolution);
  const Voxel* b = &voxels_[index(i, j, k)];
  const std::array<const Voxel*, 8> c{b, b + 1, b + n, b + n + 1, b + n * n, b + n * n + 1, b + n * n + n,
                                      b + n * n + n + 1};
  for (const Voxel* v : c) {
    if (v->weight < min_weight) return false;
  }
  const auto lerp = [](float a, float bb, float t) { return a + (bb - a) * t; };
  const float x00 = lerp(voxel_tsdf(*c[0]), voxel_tsdf(*c[1]), ax), x10 = lerp(voxel_tsdf(*c[2]), voxel_tsdf(*c[3]), ax);
  const float x01 = lerp(voxel_tsdf(*c[4]), voxel_tsdf(*c[5]), ax), x11 = lerp(voxel_tsdf(*c[6]), voxel_tsdf(*c[7]), ax);
  tsdf = lerp(lerp(x00, x10, ay), lerp(x01, x11, ay), az);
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
