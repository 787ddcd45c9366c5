#include "algo/pose/face_segmenter.h"

#include <algorithm>
#include <cmath>

#include "algo/core/assert.h"
#include "algo/pose/pose_angles.h"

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
  std::vector<std::size_t> kept;
  for (std::size_t i = 0; i < model.size(); ++i) {
    if (model.region[i] == FaceRegion::kNeck && !p_.include_neck) continue;
    points_.push_back(model.points[i]);
    normals_.push_back(model.normals[i]);
    kept.push_back(i);
  }
  num_modes_ = std::min(model.num_modes, kMaxShapeModes);
  for (int m = 0; m < num_modes_; ++m) {
    for (const std::size_t i : kept) modes_.push_back(model.mode(m, i));
  }
  // The chin and the nose tip: the lowest and the front-most face point near the midline facing
  // forwards.
  bool have_midline = false;
  Vec3f chin = Vec3f::Zero(), tip = Vec3f::Zero();
  for (std::size_t i = 0; i < model.size(); ++i) {
    if (model.region[i] != FaceRegion::kFace || std::fabs(model.points[i].x()) > 0.01f || model.normals[i].z() < 0.3f) continue;
    if (!have_midline || model.points[i].y() < chin.y()) chin = model.points[i];
    if (!have_midline || model.points[i].z() > tip.z()) tip = model.points[i];
    have_midline = true;
  }
  pivot_ = Vec3f(0.0f, chin.y() - p_.pivot_below_chin_m, chin.z() - p_.pivot_behind_chin_m);
  head_weight_.assign(points_.size(), 1.0f);
  if (p_.neck_twist && have_midline) {
    const float y1 = chin.y() - p_.neck_head_below_chin_m, y0 = chin.y() - p_.neck_torso_below_chin_m;
    for (std::size_t j = 0; j < kept.size(); ++j) {
      if (model.region[kept[j]] != FaceRegion::kNeck) continue;
      const float t = std::clamp((points_[j].y() - y0) / (y1 - y0), 0.0f, 1.0f);
      head_weight_[j] = t * t * (3.0f - 2.0f * t);
    }
  }
  const auto n = static_cast<std::size_t>(li_.width) * static_cast<std::size_t>(li_.height);
  mask_.assign(n, 0);
  tmp_.assign(n, 0);
  inner_.assign(n, 0);
  closed_.assign(n, 0);
  zbuf_.assign(n, 0.0f);
  ztmp_.assign(n, 0.0f);
  zband_.assign(n, 0);
  zband_tmp_.assign(n, 0);
  // Each point's depth band: the neck's; the eyes' (SegmentParams::eye_band_front_m), above the
  // model's nose tip; or the face's.
  band_.assign(points_.size(), kFaceBand);
  for (std::size_t j = 0; j < kept.size(); ++j) {
    const float above_tip = points_[j].y() - tip.y();
    if (model.region[kept[j]] == FaceRegion::kNeck) {
      band_[j] = kNeckBand;
    } else if (model.region[kept[j]] == FaceRegion::kScalp) {
      band_[j] = kScalpBand;
    } else if (have_midline && p_.eye_band_front_m > 0.0f && above_tip > p_.eye_band_above_tip_m[0] && above_tip < p_.eye_band_above_tip_m[1] &&
               std::fabs(points_[j].x()) >= p_.eye_band_min_abs_x_m) {
      band_[j] = kEyeBand;
    }
  }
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

void FaceSegmenter::morph(std::vector<std::uint8_t>& buf, const recon::PixelBox& b, int r, bool dilate) noexcept {
  if (r <= 0 || b.empty()) return;
  const int w = li_.width;
  for (int v = b.v0; v <= b.v1; ++v) {
    const std::size_t row = static_cast<std::size_t>(v) * static_cast<std::size_t>(w);
    morph_line(buf.data() + row, tmp_.data() + row, b.u0, b.u1, 1, r, dilate);
  }
  for (int u = b.u0; u <= b.u1; ++u) morph_line(tmp_.data() + u, buf.data() + u, b.v0, b.v1, w, r, dilate);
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
        zband_tmp_[i] = zband_[i];
        if (zbuf_[i] > 0.0f || mask_[i] == 0) continue;
        for (int d = 1; d <= r; ++d) {
          const int ua = pass == 0 ? u - d : u, va = pass == 0 ? v : v - d;
          const int ub = pass == 0 ? u + d : u, vb = pass == 0 ? v : v + d;
          std::size_t j = 0;
          if (ua >= b.u0 && va >= b.v0 && zbuf_[at(ua, va)] > 0.0f) {
            j = at(ua, va);
          } else if (ub <= b.u1 && vb <= b.v1 && zbuf_[at(ub, vb)] > 0.0f) {
            j = at(ub, vb);
          } else {
            continue;
          }
          ztmp_[i] = zbuf_[j];
          zband_tmp_[i] = zband_[j];
          break;
        }
      }
    }
    for (int v = b.v0; v <= b.v1; ++v) {
      for (int u = b.u0; u <= b.u1; ++u) {
        zbuf_[at(u, v)] = ztmp_[at(u, v)];
        zband_[at(u, v)] = zband_tmp_[at(u, v)];
      }
    }
  }
}

SegmentResult FaceSegmenter::segment(std::span<const float> depth_m, const Pose& T_cam_head, float scale,
                                     const ShapeCoeffs& shape, bool keep_dropouts) noexcept {
  FM_ASSERT(depth_m.size() == mask_.size(), "FaceSegmenter::segment: depth size differs from the intrinsics");
  clear_box(last_box_);
  const int w = li_.width, h = li_.height;
  recon::PixelBox box{w, h, -1, -1};
  const std::size_t np = points_.size();
  // The torso's pose: the head turned back by its yaw about the top of the neck (head frame).
  const float yaw = pose_angles(T_cam_head.linear()).yaw;
  const Eigen::Matrix3f Ry = Eigen::AngleAxisf(-yaw, Vec3f::UnitY()).toRotationMatrix();
  for (std::size_t i = 0; i < np; ++i) {
    Vec3f q = points_[i];
    for (int m = 0; m < num_modes_; ++m) q += shape.b[static_cast<std::size_t>(m)] * modes_[static_cast<std::size_t>(m) * np + i];
    const float wh = head_weight_[i];
    if (wh < 1.0f) q = wh * q + (1.0f - wh) * (pivot_ + Ry * (q - pivot_));
    const Vec3f p = T_cam_head.linear() * (scale * q) + T_cam_head.translation();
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
        if (mask_[k] == 0 || p.z() < zbuf_[k]) {
          zbuf_[k] = p.z();
          zband_[k] = band_[i];
        }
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
  morph(mask_, work, rc, true);
  morph(mask_, work, rc, false);
  morph(mask_, work, p_.erode_px, false);
  fill_depth(work, rc + 1);
  // The interior of the silhouette (inner_): there a pixel without a measured depth may be kept.
  const bool holes = keep_dropouts && p_.hole_interior_px >= 0;
  auto rows = [&](std::vector<std::uint8_t>& from, std::vector<std::uint8_t>& to) {
    for (int v = work.v0; v <= work.v1; ++v) {
      const auto row = static_cast<std::ptrdiff_t>(static_cast<std::size_t>(v) * static_cast<std::size_t>(w));
      std::copy(from.begin() + row + work.u0, from.begin() + row + work.u1 + 1, to.begin() + row + work.u0);
    }
  };
  if (holes) {
    rows(mask_, inner_);
    morph(inner_, work, p_.hole_interior_px, false);
  }
  // The depth test; a dropout stays a candidate (inner_) for now.
  for (int v = work.v0; v <= work.v1; ++v) {
    for (int u = work.u0; u <= work.u1; ++u) {
      const std::size_t k = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
      const bool in_model = mask_[k] != 0;
      out.model_pixels += in_model;
      const float d = depth_m[k], zm = zbuf_[k];
      const bool candidate = holes && in_model && d <= 0.0f && inner_[k] != 0;
      if (holes) inner_[k] = candidate ? 1 : 0;
      const float front = zband_[k] == kEyeBand ? p_.eye_band_front_m : p_.band_front_m;
      const float back = zband_[k] == kNeckBand ? p_.neck_band_back_m : p_.band_back_m;
      mask_[k] = in_model && d > 0.0f && zm > 0.0f && d >= zm - front && d <= zm + back ? (zband_[k] == kScalpBand ? kMaskScalp : kMaskFace) : 0;
    }
  }
  // A candidate dropout is kept iff the kept pixels enclose it (their closing by
  // hole_close_px): a hole in the face, not the sensor's shadow along the outline, which
  // borders the background on one side.
  if (holes) {
    rows(mask_, closed_);
    morph(closed_, work, p_.hole_close_px, true);
    morph(closed_, work, p_.hole_close_px, false);
  }
  recon::PixelBox kept{w, h, -1, -1};
  for (int v = work.v0; v <= work.v1; ++v) {
    for (int u = work.u0; u <= work.u1; ++u) {
      const std::size_t k = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
      if (holes && inner_[k] != 0 && closed_[k] != 0) mask_[k] = kMaskFace;
      if (mask_[k] == 0) continue;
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
