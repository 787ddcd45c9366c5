#include "algo/recon/preprocess.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "algo/core/assert.h"

namespace fm::recon {
namespace {

std::size_t at(int u, int v, int width) noexcept {
  return static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + static_cast<std::size_t>(u);
}

std::size_t pixels(const LevelIntrinsics& li) noexcept {
  return static_cast<std::size_t>(li.width) * static_cast<std::size_t>(li.height);
}

}  // namespace

FramePyramid::FramePyramid(const Intrinsics& intr, const PreprocessParams& params) : p_(params) {
  FM_ASSERT(intr.width > 0 && intr.height > 0 && intr.width % 4 == 0 && intr.height % 4 == 0,
            "image size must be positive and divisible by 4");
  for (int l = 0; l < kPyramidLevels; ++l) {
    const auto li = static_cast<std::size_t>(l);
    intr_[li] = level_intrinsics(intr, l, true);
    filtered_[li].assign(pixels(intr_[li]), 0.0f);
    maps_[li].resize(intr_[li].width, intr_[li].height);
    box_[li] = PixelBox{0, 0, intr_[li].width - 1, intr_[li].height - 1};  // everything is (validly) invalid
  }
  converted_.assign(pixels(intr_[0]), 0.0f);
  depth_.assign(pixels(intr_[0]), 0.0f);
  for (std::size_t k = 0; k < 3; ++k) {
    row_max_[k].assign(static_cast<std::size_t>(intr_[0].width), 0.0f);
    row_min_[k].assign(static_cast<std::size_t>(intr_[0].width), 0.0f);
  }
  metres_.assign(p_.encoding == DepthEncoding::kMillimetres ? std::size_t{65536} : std::size_t{kKinectNoData} + 1, 0.0f);
  for (std::size_t r = 0; r < metres_.size(); ++r) {
    const auto z = static_cast<float>(depth_sample_to_metres(p_.encoding, static_cast<std::uint16_t>(r)));
    metres_[r] = (z >= p_.min_depth_m && z <= p_.max_depth_m) ? z : 0.0f;
  }
  const float two_s2 = 2.0f * p_.bilateral_sigma_px * p_.bilateral_sigma_px;
  for (int dv = -kRadius; dv <= kRadius; ++dv) {
    for (int du = -kRadius; du <= kRadius; ++du) {
      spatial_w_[static_cast<std::size_t>((dv + kRadius) * 7 + du + kRadius)] =
          std::exp(-static_cast<float>(du * du + dv * dv) / two_s2);
    }
  }
  const float range_max = 3.0f * p_.bilateral_sigma_m;
  range_bin_inv_ = static_cast<float>(range_w_.size()) / range_max;
  for (std::size_t i = 0; i < range_w_.size(); ++i) {
    const float dz = (static_cast<float>(i) + 0.5f) / range_bin_inv_;
    range_w_[i] = std::exp(-dz * dz / (2.0f * p_.bilateral_sigma_m * p_.bilateral_sigma_m));
  }
}

void FramePyramid::convert_raw(std::span<const std::uint16_t> raw) noexcept {
  FM_ASSERT(raw.size() == converted_.size(), "raw frame size does not match the intrinsics");
  const std::size_t last = metres_.size() - 1;
  for (std::size_t i = 0; i < raw.size(); ++i) converted_[i] = metres_[std::min<std::size_t>(raw[i], last)];
}

void FramePyramid::load_raw(std::span<const std::uint16_t> raw) noexcept {
  convert_raw(raw);
  (void)drop_flying_pixels();
}

int FramePyramid::drop_flying_pixels() noexcept {
  return remove_flying_pixels(PixelBox{0, 0, intr_[0].width - 1, intr_[0].height - 1}, Vec3f::Zero(), 0.0f);
}

int FramePyramid::keep_sphere(const Vec3f& centre_cam, float radius_m) noexcept {
  // Image box of the sphere: x/z over x in [cx - r, cx + r], z in [cz - r, cz + r] (z > 0) is
  // extreme at the corners, so the box of the four corner ratios bounds the projection.
  const LevelIntrinsics& li = intr_[0];
  PixelBox box{0, 0, li.width - 1, li.height - 1};
  const float z_lo = centre_cam.z() - radius_m, z_hi = centre_cam.z() + radius_m;
  if (z_lo > 1e-3f) {
    const auto range = [&](float c, float f, float pc, int size, int& lo, int& hi) {
      const float a = (c - radius_m) / z_lo, b = (c - radius_m) / z_hi, d = (c + radius_m) / z_lo, e = (c + radius_m) / z_hi;
      const float mn = std::min(std::min(a, b), std::min(d, e)), mx = std::max(std::max(a, b), std::max(d, e));
      lo = std::max(0, static_cast<int>(std::floor(f * mn + pc)) - 1);
      hi = std::min(size - 1, static_cast<int>(std::ceil(f * mx + pc)) + 1);
    };
    range(centre_cam.x(), li.fx, li.cx, li.width, box.u0, box.u1);
    range(centre_cam.y(), li.fy, li.cy, li.height, box.v0, box.v1);
  }
  return remove_flying_pixels(box, centre_cam, radius_m);
}

int FramePyramid::remove_flying_pixels(PixelBox box, const Vec3f& centre_cam, float radius_m) noexcept {
  const LevelIntrinsics& li = intr_[0];
  const int w = li.width, h = li.height;
  for (int v = depth_box_.v0; v <= depth_box_.v1; ++v) {
    for (int u = depth_box_.u0; u <= depth_box_.u1; ++u) depth_[at(u, v, w)] = 0.0f;
  }
  // The border has no full neighbourhood: never kept.
  box.u0 = std::max(box.u0, 1);
  box.v0 = std::max(box.v0, 1);
  box.u1 = std::min(box.u1, w - 2);
  box.v1 = std::min(box.v1, h - 2);
  const float r2 = radius_m * radius_m;
  PixelBox b{w, h, -1, -1};
  int kept = 0;
  if (box.u0 > box.u1 || box.v0 > box.v1) {
    depth_box_ = PixelBox{};
    return 0;
  }
  // A sample is a flying pixel if a valid 3x3 neighbour differs from it by more than
  // flying_jump_rel of its depth: |zn - z| > limit for some valid zn <=> max zn - z > limit or
  // z - min zn > limit (invalid samples are 0: they never raise the max, and are left out of the
  // min). Rounding is monotonic, so this gives the same pixels as comparing each neighbour, at
  // a few operations a pixel instead of nine tests with branches (issue 19: the pass runs over
  // the whole frame before the head is known). Separable: 3-wide rows, then 3 rows.
  constexpr float kNone = std::numeric_limits<float>::infinity();
  const auto row_extremes = [&](int v) {
    const std::size_t k = static_cast<std::size_t>(v % 3);
    const float* z = &converted_[at(0, v, w)];
    float* mx = row_max_[k].data();
    float* mn = row_min_[k].data();
    for (int u = box.u0; u <= box.u1; ++u) {
      const float a = z[u - 1], c = z[u], d = z[u + 1];
      mx[u] = std::max(std::max(a, c), d);
      mn[u] = std::min(std::min(a > 0.0f ? a : kNone, c > 0.0f ? c : kNone), d > 0.0f ? d : kNone);
    }
  };
  row_extremes(box.v0 - 1);
  row_extremes(box.v0);
  for (int v = box.v0; v <= box.v1; ++v) {
    row_extremes(v + 1);
    const float* above_max = row_max_[static_cast<std::size_t>((v + 2) % 3)].data();
    const float* here_max = row_max_[static_cast<std::size_t>(v % 3)].data();
    const float* below_max = row_max_[static_cast<std::size_t>((v + 1) % 3)].data();
    const float* above_min = row_min_[static_cast<std::size_t>((v + 2) % 3)].data();
    const float* here_min = row_min_[static_cast<std::size_t>(v % 3)].data();
    const float* below_min = row_min_[static_cast<std::size_t>((v + 1) % 3)].data();
    for (int u = box.u0; u <= box.u1; ++u) {
      const float z = converted_[at(u, v, w)];
      if (z <= 0.0f) continue;
      const float limit = p_.flying_jump_rel * z;
      const float mx = std::max(std::max(above_max[u], here_max[u]), below_max[u]);
      const float mn = std::min(std::min(above_min[u], here_min[u]), below_min[u]);
      if (mx - z > limit || z - mn > limit) continue;
      if (radius_m > 0.0f && (li.backproject(u, v, z) - centre_cam).squaredNorm() > r2) continue;
      depth_[at(u, v, w)] = z;
      ++kept;
      b.u0 = std::min(b.u0, u);
      b.u1 = std::max(b.u1, u);
      b.v0 = std::min(b.v0, v);
      b.v1 = std::max(b.v1, v);
    }
  }
  depth_box_ = b.empty() ? PixelBox{} : b;
  return kept;
}

int FramePyramid::keep_mask(std::span<const std::uint8_t> mask) noexcept {
  FM_ASSERT(mask.size() == depth_.size(), "mask size does not match the intrinsics");
  const int w = intr_[0].width;
  int kept = 0;
  PixelBox b{w, intr_[0].height, -1, -1};
  for (int v = depth_box_.v0; v <= depth_box_.v1; ++v) {
    for (int u = depth_box_.u0; u <= depth_box_.u1; ++u) {
      const std::size_t i = at(u, v, w);
      if (depth_[i] <= 0.0f) continue;
      if (mask[i] == 0) {
        depth_[i] = 0.0f;
        continue;
      }
      ++kept;
      b.u0 = std::min(b.u0, u);
      b.u1 = std::max(b.u1, u);
      b.v0 = std::min(b.v0, v);
      b.v1 = std::max(b.v1, v);
    }
  }
  depth_box_ = b.empty() ? PixelBox{} : b;
  return kept;
}

int FramePyramid::mask_outside_sphere(const Vec3f& centre_cam, float radius_m) noexcept {
  const LevelIntrinsics& li = intr_[0];
  const float r2 = radius_m * radius_m;
  int kept = 0;
  PixelBox b{li.width, li.height, -1, -1};
  for (int v = depth_box_.v0; v <= depth_box_.v1; ++v) {
    for (int u = depth_box_.u0; u <= depth_box_.u1; ++u) {
      float& z = depth_[at(u, v, li.width)];
      if (z <= 0.0f) continue;
      if ((li.backproject(u, v, z) - centre_cam).squaredNorm() > r2) {
        z = 0.0f;
        continue;
      }
      ++kept;
      b.u0 = std::min(b.u0, u);
      b.u1 = std::max(b.u1, u);
      b.v0 = std::min(b.v0, v);
      b.v1 = std::max(b.v1, v);
    }
  }
  depth_box_ = b.empty() ? PixelBox{} : b;
  return kept;
}

void FramePyramid::build_levels() noexcept {
  const PixelBox& b = depth_box_;  // masking usually leaves only the head's pixels in it
  // Clear what the previous frame wrote, then work inside the new boxes only.
  for (int l = 0; l < kPyramidLevels; ++l) {
    const auto li = static_cast<std::size_t>(l);
    const PixelBox& old = box_[li];
    for (int v = old.v0; v <= old.v1; ++v) {
      for (int u = old.u0; u <= old.u1; ++u) {
        const std::size_t i = at(u, v, intr_[li].width);
        filtered_[li][i] = 0.0f;
        maps_[li].vertices[i] = invalid_vec3f();
        maps_[li].normals[i] = invalid_vec3f();
      }
    }
    box_[li] = b.empty() ? PixelBox{} : PixelBox{b.u0 >> l, b.v0 >> l, b.u1 >> l, b.v1 >> l};
  }
  bilateral();
  for (int l = 1; l < kPyramidLevels; ++l) downsample(l);
  for (int l = 0; l < kPyramidLevels; ++l) compute_maps(l);
}

template <typename Drop>
int FramePyramid::drop_points_where(Drop drop) noexcept {
  valid_points_ = 0;
  for (int l = 0; l < kPyramidLevels; ++l) {
    PointNormalMap& m = maps_[static_cast<std::size_t>(l)];
    const PixelBox& b = box_[static_cast<std::size_t>(l)];
    for (int v = b.v0; v <= b.v1; ++v) {
      for (int u = b.u0; u <= b.u1; ++u) {
        const std::size_t i = m.index(u, v);
        if (is_valid(m.vertices[i]) && drop(l, u, v, m.vertices[i])) {
          m.vertices[i] = invalid_vec3f();
          m.normals[i] = invalid_vec3f();
        }
        if (l == 0 && is_valid(m.normals[i])) ++valid_points_;
      }
    }
  }
  return valid_points_;
}

int FramePyramid::drop_points_below(float y_max_cam) noexcept {
  return drop_points_where([y_max_cam](int, int, int, const Vec3f& p) { return p.y() > y_max_cam; });
}

int FramePyramid::drop_points_masked(std::span<const std::uint8_t> mask, std::uint8_t value) noexcept {
  FM_ASSERT(mask.size() == depth_.size(), "mask size does not match the intrinsics");
  const int w0 = intr_[0].width;
  return drop_points_where([&](int l, int u, int v, const Vec3f&) {
    const int s = 1 << l, half = s / 2;  // the level-0 pixel at a coarser pixel's centre
    return mask[at(u * s + half, v * s + half, w0)] == value;
  });
}

void FramePyramid::bilateral() noexcept {
  const int w = intr_[0].width, h = intr_[0].height;
  std::vector<float>& out = filtered_[0];
  const auto bins = static_cast<int>(range_w_.size());
  const PixelBox& b = box_[0];
  for (int v = b.v0; v <= b.v1; ++v) {
    for (int u = b.u0; u <= b.u1; ++u) {
      const float z = depth_[at(u, v, w)];
      if (z <= 0.0f) {
        out[at(u, v, w)] = 0.0f;
        continue;
      }
      float sum = 0.0f, wsum = 0.0f;
      for (int dv = -kRadius; dv <= kRadius; ++dv) {
        const int vv = v + dv;
        if (vv < 0 || vv >= h) continue;
        for (int du = -kRadius; du <= kRadius; ++du) {
          const int uu = u + du;
          if (uu < 0 || uu >= w) continue;
          const float zn = depth_[at(uu, vv, w)];
          if (zn <= 0.0f) continue;
          const int bin = static_cast<int>(std::fabs(zn - z) * range_bin_inv_);
          if (bin >= bins) continue;
          const float wt = spatial_w_[static_cast<std::size_t>((dv + kRadius) * 7 + du + kRadius)] *
                           range_w_[static_cast<std::size_t>(bin)];
          sum += wt * zn;
          wsum += wt;
        }
      }
      out[at(u, v, w)] = sum / wsum;  // wsum > 0: the centre pixel always contributes
    }
  }
}

void FramePyramid::downsample(int level) noexcept {
  const std::vector<float>& in = filtered_[static_cast<std::size_t>(level - 1)];
  std::vector<float>& out = filtered_[static_cast<std::size_t>(level)];
  const int wi = intr_[static_cast<std::size_t>(level - 1)].width;
  const LevelIntrinsics& lo = intr_[static_cast<std::size_t>(level)];
  const PixelBox& b = box_[static_cast<std::size_t>(level)];
  for (int v = b.v0; v <= b.v1; ++v) {
    for (int u = b.u0; u <= b.u1; ++u) {
      const std::array<float, 4> z{in[at(2 * u, 2 * v, wi)], in[at(2 * u + 1, 2 * v, wi)],
                                   in[at(2 * u, 2 * v + 1, wi)], in[at(2 * u + 1, 2 * v + 1, wi)]};
      float ref = 0.0f, sum = 0.0f;
      int n = 0;
      for (const float zi : z) {
        if (zi <= 0.0f) continue;
        if (n == 0) ref = zi;
        if (std::fabs(zi - ref) > p_.pyramid_consistency_m) continue;
        sum += zi;
        ++n;
      }
      out[at(u, v, lo.width)] = n > 0 ? sum / static_cast<float>(n) : 0.0f;
    }
  }
}

void FramePyramid::compute_maps(int level) noexcept {
  const auto l = static_cast<std::size_t>(level);
  const LevelIntrinsics& li = intr_[l];
  const std::vector<float>& z = filtered_[l];
  PointNormalMap& m = maps_[l];
  const float jump = p_.normal_jump_rel * static_cast<float>(1 << level);
  int valid = 0;
  const PixelBox& b = box_[l];
  for (int v = b.v0; v <= b.v1; ++v) {
    for (int u = b.u0; u <= b.u1; ++u) {
      const std::size_t i = at(u, v, li.width);
      const float zc = z[i];
      m.vertices[i] = zc > 0.0f ? li.backproject(u, v, zc) : invalid_vec3f();
      m.normals[i] = invalid_vec3f();
      if (zc <= 0.0f || u == 0 || v == 0 || u == li.width - 1 || v == li.height - 1) continue;
      const float zl = z[i - 1], zr = z[i + 1], zu = z[i - static_cast<std::size_t>(li.width)],
                  zd = z[i + static_cast<std::size_t>(li.width)];
      const float lim = jump * zc;
      if (zl <= 0 || zr <= 0 || zu <= 0 || zd <= 0 || std::fabs(zl - zc) > lim || std::fabs(zr - zc) > lim ||
          std::fabs(zu - zc) > lim || std::fabs(zd - zc) > lim) {
        continue;
      }
      const Vec3f dx = li.backproject(u + 1, v, zr) - li.backproject(u - 1, v, zl);
      const Vec3f dy = li.backproject(u, v + 1, zd) - li.backproject(u, v - 1, zu);
      Vec3f n = dx.cross(dy);
      const float len = n.norm();
      if (len <= 0.0f) continue;
      n /= len;
      if (n.dot(m.vertices[i]) > 0.0f) n = -n;  // face the camera
      m.normals[i] = n;
      ++valid;
    }
  }
  if (level == 0) valid_points_ = valid;
}

}  // namespace fm::recon
