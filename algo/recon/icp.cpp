#include "algo/recon/icp.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Cholesky>

#include "algo/core/assert.h"
#include "algo/core/outer_product.h"
#include "algo/recon/icp_kernel.h"

namespace fm::recon {
namespace {

constexpr float kDeg = std::numbers::pi_v<float> / 180.0f;

// Associates every frame pixel of `level` and accumulates the normal equations at T_world_cam.
IcpPartial accumulate(const IcpParams& p, const ModelPyramid& model, const FramePyramid& frame, int level,
                      const Pose& T_world_cam, IcpWorkspace& ws) noexcept {
  const PointNormalMap& fm_map = frame.map(level);
  const auto ml = static_cast<std::size_t>(std::max(level, model.first_level));
  const PointNormalMap& mm = model.maps[ml];
  const LevelIntrinsics& mi = model.intr[ml];
  const Pose T_model_cam = model.T_world_cam.inverse() * T_world_cam;
  const float min_cos = std::cos(p.max_angle_deg * kDeg);
  const PixelBox& box = frame.valid_box(level);  // outside it the frame has no point
  for (int v = box.v0; v <= box.v1; ++v) {
    IcpPartial& row = ws.rows[static_cast<std::size_t>(v)];
    row = IcpPartial{};
    for (int u = box.u0; u <= box.u1; ++u) {
      const std::size_t i = fm_map.index(u, v);
      if (!is_valid(fm_map.normals[i])) continue;
      const Vec3f q = T_model_cam * fm_map.vertices[i];
      if (q.z() <= 0.0f) continue;
      const float uf = mi.fx * q.x() / q.z() + mi.cx + 0.5f, vf = mi.fy * q.y() / q.z() + mi.cy + 0.5f;
      if (!(uf >= 0.0f && vf >= 0.0f && uf < static_cast<float>(mi.width) && vf < static_cast<float>(mi.height))) continue;
      const std::size_t j = mm.index(static_cast<int>(uf), static_cast<int>(vf));
      if (!is_valid(mm.normals[j])) continue;
      Eigen::Matrix<float, 6, 1> J;
      float r = 0;
      const Vec3f pw = T_world_cam * fm_map.vertices[i];
      const Vec3f nw = T_world_cam.linear() * fm_map.normals[i];
      if (!point_to_plane_row(pw, nw, mm.vertices[j], mm.normals[j], p.max_dist_m, min_cos, J, r)) continue;
      const Eigen::Matrix<double, 6, 1> Jd = J.cast<double>();
      add_outer_lower(row.A, Jd);
      row.b -= Jd * static_cast<double>(r);
      row.sse += static_cast<double>(r) * static_cast<double>(r);
      ++row.count;
    }
  }
  IcpPartial sum;
  for (int v = box.v0; v <= box.v1; ++v) {
    const IcpPartial& row = ws.rows[static_cast<std::size_t>(v)];
    sum.A += row.A;
    sum.b += row.b;
    sum.sse += row.sse;
    sum.count += row.count;
  }
  sum.A.triangularView<Eigen::StrictlyUpper>() = sum.A.transpose();
  return sum;
}

// Solves A x = b and applies x = (w, t) as T <- (exp(w), t) T. False if singular.
bool step(const IcpPartial& s, Pose& T, float& update) noexcept {
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(s.A);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return false;
  const Eigen::Matrix<double, 6, 1> x = ldlt.solve(s.b);
  if (!x.allFinite()) return false;
  // Reject a near-singular direction: the 6x6 system of a plane or sphere is rank-deficient.
  if (ldlt.vectorD().minCoeff() <= 1e-9 * ldlt.vectorD().maxCoeff()) return false;
  const Eigen::Vector3f w = x.head<3>().cast<float>(), t = x.tail<3>().cast<float>();
  Pose D = Pose::Identity();
  const float angle = w.norm();
  if (angle > 0.0f) D.linear() = Eigen::AngleAxisf(angle, w / angle).toRotationMatrix();
  D.translation() = t;
  T = D * T;
  update = angle + t.norm();
  return true;
}

TrackQuality judge(const IcpParams& p, const IcpResult& r, const Pose& initial, const Vec3f& pivot_world) noexcept {
  // The head moved by jump; its centre by |jump * c - c|, c the head centre in that camera frame.
  const Pose jump = initial.inverse() * r.T_world_cam;
  const Vec3f c = initial.inverse() * pivot_world;
  if (r.inliers < p.min_inliers || r.inlier_ratio < p.lost_ratio || r.rms_m > p.lost_rms_m ||
      (jump * c - c).norm() > p.max_jump_m || rotation_angle_rad(jump) > p.max_jump_deg * kDeg) {
    return TrackQuality::kLost;
  }
  if (r.inlier_ratio < p.good_ratio || r.rms_m > p.good_rms_m) return TrackQuality::kPoor;
  return TrackQuality::kGood;
}

}  // namespace

const char* track_quality_name(TrackQuality q) noexcept {
  switch (q) {
    case TrackQuality::kGood: return "good";
    case TrackQuality::kPoor: return "poor";
    case TrackQuality::kLost: return "lost";
  }
  return "unknown";
}

IcpResult icp_track(const IcpParams& p, const ModelPyramid& model, const FramePyramid& frame, const Pose& initial,
                    const Vec3f& pivot_world, IcpWorkspace& ws) noexcept {
  FM_ASSERT(ws.rows.size() >= static_cast<std::size_t>(frame.map(0).height), "ICP workspace too small");
  IcpResult res;
  res.T_world_cam = initial;
  Pose T = initial;
  for (int level = kPyramidLevels - 1; level >= 0; --level) {
    for (int it = 0; it < p.iterations[static_cast<std::size_t>(level)]; ++it) {
      const IcpPartial s = accumulate(p, model, frame, level, T, ws);
      float update = 0;
      if (s.count < 6 || !step(s, T, update)) {
        if (level == 0) return res;  // singular at the finest level: lost
        break;
      }
      ++res.iterations;
      if (update < p.min_update) break;
    }
  }
  const IcpPartial fin = accumulate(p, model, frame, 0, T, ws);
  res.T_world_cam = T;
  res.inliers = fin.count;
  res.rms_m = fin.count > 0 ? static_cast<float>(std::sqrt(fin.sse / fin.count)) : 0.0f;
  res.inlier_ratio = frame.valid_points() > 0
                         ? static_cast<float>(fin.count) / static_cast<float>(frame.valid_points())
                         : 0.0f;
  res.quality = judge(p, res, initial, pivot_world);
  if (res.quality == TrackQuality::kLost) res.T_world_cam = initial;
  return res;
}

}  // namespace fm::recon
