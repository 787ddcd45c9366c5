#include "algo/pose/face_segmenter.h"

#include <algorithm>
#include <cmath>

#include "algo/core/assert.h"

namespace fm::pose {
namespace {

recon::PixelBox grow(const recon::PixelBox& b, int r, int w, int h) noexcept {
  if (b.empty()) return b;
  return {std::max(0, b.u0 - r), std::max(0, b.v0 - r), std::min(w - 1, b.u1 + r), std::min(h - 1, b.v1 + r)};
}

// Running-count morphology along one line: out[i] = 1 iff (dilate) any / (erode) all of
// in[i-r..i+r] inside [lo, hi] is set. Pixels outside [lo, hi] count as unset.
void morph_line(const std::uint8_t* in, std::uint8_t* out, int lo, int hi, int stride, int r, bool dilate) noexcept {
  int count = 0;
  const int win = 2 * r + 1;
  for (int i = lo; i <= std::min(hi, lo + r - 1); ++i) count += in[i * stride] != 0;
  for (int i = lo; i <= hi; ++i) {
    const int add = i + r, sub = i - r - 1;
    if (add <= hi) count += in[add * stride] != 0;
    if (sub >= lo) count -= in[sub * stride] != 0;
    out[i * stride] = dilate ? static_cast<std::uint8_t>(count > 0) : static_cast<std::uint8_t>(count == win);
  }
}

}  // namespace

FaceSegmenter::FaceSegmenter(const Intrinsics& intr, const FaceModel& model, const SegmentParams& p)
    : p_(p), li_(recon::level_intrinsics(intr, 0, false)), spacing_m_(model.spacing_m) {
  for (std::size_t i = 0; i < model.size(); ++i) {
    if (model.region[i] == FaceRegion::kNeck && !p_.include_neck) continue;
    points_.push_back(model.points[i]);
    normals_.push_back(model.normals[i]);
  }
  const auto n = static_cast<std::size_t>(li_.width) * static_cast<std::size_t>(li_.height);
  mask_.assign(n, 0);
  tmp_.assign(n, 0);
  zbuf_.assign(n, 0.0f);
  ztmp_.assign(n, 0.0f);
}

void FaceSegmenter::clear_box(const recon::PixelBox& b) noexcept {
  if (b.empty()) return;
  for (int v = b.v0; v <= b.v1; ++v) {
    const auto row = static_cast<std::size_t>(v) * static_cast<std::size_t>(li_.width);
    std::fill(mask_.begin() + static_cast<std::ptrdiff_t>(row) + b.u0, mask_.begin() + static_cast<std::ptrdiff_t>(row) + b.u1 + 1, std::uint8_t{0});
    std::fill(zbuf_.begin() + static_cast<std::ptrdiff_t>(row) + b.u0, zbuf_.begin() + static_cast<std::ptrdiff_t>(row) + b.u1 + 1, 0.0f);
  }
}

void FaceSegmenter::clear() noexcept {
  clear_box(last_box_);
  last_box_ = recon::PixelBox{};
}

void FaceSegmenter::dilate(const recon::PixelBox& b, int r) noexcept {
  if (r <= 0 || b.empty()) return;
  const int w = li_.width;
  for (int v = b.v0; v <= b.v1; ++v) {
    const std::size_t row = static_cast<std::size_t>(v) * static_cast<std::size_t>(w);
    morph_line(mask_.data() + row, tmp_.data() + row, b.u0, b.u1, 1, r, true);
  }
  for (int u = b.u0; u <= b.u1; ++u) morph_line(tmp_.data() + u, mask_.data() + u, b.v0, b.v1, w, r, true);
}

void FaceSegmenter::erode(const recon::PixelBox& b, int r) noexcept {
  if (r <= 0 || b.empty()) return;
  const int w = li_.width;
  for (int v = b.v0; v <= b.v1; ++v) {
    const std::size_t row = static_cast<std::size_t>(v) * static_cast<std::size_t>(w);
    morph_line(mask_.data() + row, tmp_.data() + row, b.u0, b.u1, 1, r, false);
  }
  for (int u = b.u0; u <= b.u1; ++u) morph_line(tmp_.data() + u, mask_.data() + u, b.v0, b.v1, w, r, false);
}

// Pixels of the mask without a model depth take the nearest one along the row, then the column.
void FaceSegmenter::fill_depth(const recon::PixelBox& b, int r) noexcept {
  const int w = li_.width;
  auto at = [w](int u, int v) { return static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u); };
  for (int pass = 0; pass < 2; ++pass) {
    for (int v = b.v0; v <= b.v1; ++v) {
      for (int u = b.u0; u <= b.u1; ++u) {
        const std::size_t i = at(u, v);
        ztmp_[i] = zbuf_[i];
        if (zbuf_[i] > 0.0f || mask_[i] == 0) continue;
        for (int d = 1; d <= r; ++d) {
          const int ua = pass == 0 ? u - d : u, va = pass == 0 ? v : v - d;
          const int ub = pass == 0 ? u + d : u, vb = pass == 0 ? v : v + d;
          if (ua >= b.u0 && va >= b.v0 && zbuf_[at(ua, va)] > 0.0f) { ztmp_[i] = zbuf_[at(ua, va)]; break; }
          if (ub <= b.u1 && vb <= b.v1 && zbuf_[at(ub, vb)] > 0.0f) { ztmp_[i] = zbuf_[at(ub, vb)]; break; }
        }
      }
    }
    for (int v = b.v0; v <= b.v1; ++v) {
      for (int u = b.u0; u <= b.u1; ++u) zbuf_[at(u, v)] = ztmp_[at(u, v)];
    }
  }
}

SegmentResult FaceSegmenter::segment(std::span<const float> depth_m, const Pose& T_cam_head, float scale) noexcept {
  FM_ASSERT(depth_m.size() == mask_.size(), "FaceSegmenter::segment: depth size differs from the intrinsics");
  clear_box(last_box_);
  const int w = li_.width, h = li_.height;
  recon::PixelBox box{w, h, -1, -1};
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const Vec3f p = T_cam_head.linear() * (scale * points_[i]) + T_cam_head.translation();
    const Vec3f n = T_cam_head.linear() * normals_[i];
    if (p.z() <= 0.1f || n.dot(p) >= 0.0f) continue;
    const float fu = li_.fx * p.x() / p.z() + li_.cx, fv = li_.fy * p.y() / p.z() + li_.cy;
    const int r = std::max(1, static_cast<int>(std::lround(p_.splat_scale * li_.fx * spacing_m_ / p.z())));
    const int uc = static_cast<int>(std::lround(fu)), vc = static_cast<int>(std::lround(fv));
    const int u0 = std::max(0, uc - r), u1 = std::min(w - 1, uc + r), v0 = std::max(0, vc - r), v1 = std::min(h - 1, vc + r);
    if (u0 > u1 || v0 > v1) continue;
    for (int v = v0; v <= v1; ++v) {
      for (int u = u0; u <= u1; ++u) {
        const std::size_t k = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
        if (mask_[k] == 0 || p.z() < zbuf_[k]) zbuf_[k] = p.z();
        mask_[k] = 1;
      }
    }
    box.u0 = std::min(box.u0, u0);
    box.v0 = std::min(box.v0, v0);
    box.u1 = std::max(box.u1, u1);
    box.v1 = std::max(box.v1, v1);
  }
  SegmentResult out;
  if (box.empty()) {
    last_box_ = box;
    return out;
  }
  const int rc = p_.close_radius_px;
  const recon::PixelBox work = grow(box, rc + 1, w, h);
  last_box_ = work;
  dilate(work, rc);
  erode(work, rc);
  erode(work, p_.erode_px);
  fill_depth(work, rc + 1);
  recon::PixelBox kept{w, h, -1, -1};
  for (int v = work.v0; v <= work.v1; ++v) {
    for (int u = work.u0; u <= work.u1; ++u) {
      const std::size_t k = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
      if (mask_[k] == 0) continue;
      ++out.model_pixels;
      const float d = depth_m[k], zm = zbuf_[k];
      const bool keep = d > 0.0f && zm > 0.0f && d >= zm - p_.band_front_m && d <= zm + p_.band_back_m;
      mask_[k] = keep ? 1 : 0;
      if (!keep) continue;
      ++out.pixels;
      kept.u0 = std::min(kept.u0, u);
      kept.v0 = std::min(kept.v0, v);
      kept.u1 = std::max(kept.u1, u);
      kept.v1 = std::max(kept.v1, v);
    }
  }
  out.box = out.pixels > 0 ? kept : recon::PixelBox{};
  return out;
}

}  // namespace fm::pose
