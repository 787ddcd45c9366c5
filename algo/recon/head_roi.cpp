#include "algo/recon/head_roi.h"

#include <array>

#include "algo/core/assert.h"

namespace fm::recon {
namespace {

constexpr float kBinM = 0.01f;
constexpr float kHistMinM = 0.0f;
constexpr int kBins = 512;  // 0 .. 5.12 m

float nearest_depth(std::span<const float> depth, const LevelIntrinsics& li, const HeadRoiParams& p) noexcept {
  std::array<int, kBins> hist{};
  const int mu = static_cast<int>(static_cast<float>(li.width) * (1.0f - p.central_fraction) * 0.5f);
  const int mv = static_cast<int>(static_cast<float>(li.height) * (1.0f - p.central_fraction) * 0.5f);
  for (int v = mv; v < li.height - mv; ++v) {
    for (int u = mu; u < li.width - mu; ++u) {
      const float z = depth[static_cast<std::size_t>(v * li.width + u)];
      if (z <= 0.0f) continue;
      const int b = static_cast<int>((z - kHistMinM) / kBinM);
      if (b >= 0 && b < kBins) ++hist[static_cast<std::size_t>(b)];
    }
  }
  for (int b = 0; b < kBins; ++b) {
    if (hist[static_cast<std::size_t>(b)] >= p.min_bin_pixels) return kHistMinM + static_cast<float>(b) * kBinM;
  }
  return 0.0f;
}

int top_row(std::span<const float> depth, const LevelIntrinsics& li, float z_max, int min_row_pixels) noexcept {
  for (int v = 0; v < li.height; ++v) {
    int n = 0;
    for (int u = 0; u < li.width; ++u) {
      const float z = depth[static_cast<std::size_t>(v * li.width + u)];
      if (z > 0.0f && z < z_max) ++n;
    }
    if (n >= min_row_pixels) return v;
  }
  return -1;
}

}  // namespace

HeadRoi find_head_roi(std::span<const float> depth, const LevelIntrinsics& li, const HeadRoiParams& p) noexcept {
  FM_ASSERT(depth.size() == static_cast<std::size_t>(li.width) * static_cast<std::size_t>(li.height),
            "depth size does not match the intrinsics");
  HeadRoi roi;
  roi.nearest_m = nearest_depth(depth, li, p);
  if (roi.nearest_m <= 0.0f) return roi;
  const float z_max = roi.nearest_m + p.blob_depth_m;
  const int v_top = top_row(depth, li, z_max, p.min_row_pixels);
  if (v_top < 0) return roi;
  const float y_limit = li.backproject(0, v_top, roi.nearest_m).y() + p.upper_part_m;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();  // double: up to 300k terms
  int n = 0;
  for (int v = v_top; v < li.height; ++v) {
    for (int u = 0; u < li.width; ++u) {
      const float z = depth[static_cast<std::size_t>(v * li.width + u)];
      if (z <= 0.0f || z >= z_max) continue;
      const Vec3f q = li.backproject(u, v, z);
      if (q.y() > y_limit) continue;
      sum += q.cast<double>();
      ++n;
    }
  }
  roi.pixels = n;
  if (n < p.min_pixels) return roi;
  roi.centre_cam = (sum / static_cast<double>(n)).cast<float>() + Vec3f(0.0f, 0.0f, p.centre_offset_m);
  roi.radius_m = p.radius_m;
  roi.found = true;
  return roi;
}

}  // namespace fm::recon
