// Per-voxel TSDF math (STYLE G7): stateless inline kernels shared by integration, raycasting
// and surface extraction [Curless & Levoy 1996; Newcombe et al. 2011].
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace fm::recon {

// 4 bytes a voxel: the truncated signed distance in units of the truncation, [-1, 1], stored
// as int16 (resolution 3e-5 of the truncation, far below the sensor noise) and the number of
// observations averaged so far (0 = never seen, capped at the max weight).
struct Voxel {
  std::int16_t tsdf = 0;
  std::uint16_t weight = 0;
};

inline constexpr float kTsdfScale = 32767.0f;

inline float voxel_tsdf(const Voxel& v) noexcept { return static_cast<float>(v.tsdf) / kTsdfScale; }

// Rounds half away from zero (as lround, without the library call: this runs per voxel).
inline std::int16_t encode_tsdf(float f) noexcept {
  const float x = std::clamp(f, -1.0f, 1.0f) * kTsdfScale;
  return static_cast<std::int16_t>(x >= 0.0f ? x + 0.5f : x - 0.5f);
}

// Fuses one observation. sdf_m = measured depth minus the voxel's depth along the optical axis
// (positive in front of the surface). Voxels more than trunc_m behind the surface are not
// touched (occluded: nothing is known there). Running weighted average with unit weight per
// observation, weight capped at max_w so that the model can follow slow changes.
// Returns true if the voxel was updated.
// 1 / (w + 1) for the usual weights: the running average multiplies instead of dividing (this
// runs per voxel); computed at compile time, so every platform uses the same values.
inline constexpr std::array<float, 256> kInvWeightPlusOne = [] {
  std::array<float, 256> t{};
  for (std::size_t w = 0; w < t.size(); ++w) t[w] = 1.0f / (static_cast<float>(w) + 1.0f);
  return t;
}();

inline bool update_voxel(Voxel& v, float sdf_m, float trunc_m, std::uint16_t max_w) noexcept {
  if (sdf_m < -trunc_m) return false;
  const float f = std::min(1.0f, sdf_m / trunc_m);
  const float w = static_cast<float>(v.weight);
  const float inv = v.weight < kInvWeightPlusOne.size() ? kInvWeightPlusOne[v.weight] : 1.0f / (w + 1.0f);
  const float fused = (voxel_tsdf(v) * w + f) * inv;
  v.tsdf = encode_tsdf(fused);
  v.weight = static_cast<std::uint16_t>(std::min<int>(v.weight + 1, max_w));
  return true;
}

// Linear interpolation of the zero crossing between two samples of opposite sign: the
// fraction of the way from a (value fa) to b (value fb). Pre: fa != fb.
inline float zero_crossing_fraction(float fa, float fb) noexcept { return fa / (fa - fb); }

}  // namespace fm::recon
