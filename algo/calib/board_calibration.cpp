#include "algo/calib/board_calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include <Eigen/Eigenvalues>

#include "algo/core/assert.h"

namespace fm::calib {
namespace {

constexpr double kHistBin = 0.01;      // metres
constexpr int kHistWindow = 15;        // bins: a board tilted by up to ~15 deg spans less than 15 cm
constexpr double kMinDepth = 0.3, kMaxDepth = 5.0;
constexpr double kMaxScaleError = 0.10;  // |f_true / f_declared - 1| beyond this: not this target

Error not_found(const std::string& what) { return Error{ErrorCode::kNotFound, what}; }

struct Plane {
  Vec3 n{0.0, 0.0, -1.0};  // unit, towards the camera
  double d = 0.0;          // n.p = d on the plane
  double distance(const Vec3& p) const { return n.dot(p) - d; }
};

// Least-squares plane through points (the smallest principal axis of their covariance).
Plane fit_plane(const std::vector<Vec3>& pts) {
  Vec3 mean = Vec3::Zero();
  for (const Vec3& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Vec3& p : pts) cov += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Plane pl;
  pl.n = es.eigenvectors().col(0);
  if (pl.n.z() > 0.0) pl.n = -pl.n;
  pl.d = pl.n.dot(mean);
  return pl;
}

// Solves the pairs' equations u dx^2 + w dy^2 = L^2 - dz^2 (each row / L), leaving out the
// pairs of hole `skip` (-1: none). Returns false when degenerate.
struct Pair {
  int a, b;
  Vec3 d;    // declared back-projected difference
  double L;  // true length
};
bool solve_scales(const std::vector<Pair>& pairs, int skip, double* sx, double* sy) {
  Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
  Eigen::Vector2d r = Eigen::Vector2d::Zero();
  for (const Pair& p : pairs) {
    if (p.a == skip || p.b == skip) continue;
    const Eigen::Vector2d row(p.d.x() * p.d.x() / p.L, p.d.y() * p.d.y() / p.L);
    const double rhs = (p.L * p.L - p.d.z() * p.d.z()) / p.L;
    A += row * row.transpose();
    r += row * rhs;
  }
  if (std::abs(A.determinant()) <= 1e-12 * A.squaredNorm()) return false;
  const Eigen::Vector2d uw = A.ldlt().solve(r);
  if (!(uw.x() > 0.0) || !(uw.y() > 0.0)) return false;
  *sx = 1.0 / std::sqrt(uw.x());
  *sy = 1.0 / std::sqrt(uw.y());
  return true;
}

double spacing_rms(const std::vector<Pair>& pairs, double sx, double sy) {
  double ss = 0.0;
  for (const Pair& p : pairs) {
    const double len = Vec3(p.d.x() / sx, p.d.y() / sy, p.d.z()).norm();
    ss += (len - p.L) * (len - p.L);
  }
  return std::sqrt(ss / static_cast<double>(pairs.size()));
}

}  // namespace

DepthAverage::DepthAverage(int width, int height)
    : width_(width), height_(height), sum_(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), 0.0),
      count_(sum_.size(), 0) {}

void DepthAverage::add(std::span<const std::uint16_t> frame, DepthEncoding encoding) {
  FM_ASSERT(frame.size() == sum_.size(), "DepthAverage::add: frame size");
  for (std::size_t i = 0; i < frame.size(); ++i) {
    const double z = depth_sample_to_metres(encoding, frame[i]);
    if (z > 0.0) {
      sum_[i] += z;
      ++count_[i];
    }
  }
  ++frames_;
}

std::vector<float> DepthAverage::mean(double min_share) const {
  std::vector<float> out(sum_.size(), 0.0f);
  const double need = std::max(1.0, min_share * frames_);
  for (std::size_t i = 0; i < sum_.size(); ++i) {
    if (count_[i] >= need) out[i] = static_cast<float>(sum_[i] / count_[i]);
  }
  return out;
}

Result<BoardCalibration> calibrate_from_board(std::span<const float> depth, const Intrinsics& K, const BoardTarget& target,
                                              const BoardCalibrationParams& params) {
  const int W = K.width, H = K.height;
  if (W <= 2 || H <= 2 || depth.size() != static_cast<std::size_t>(W) * static_cast<std::size_t>(H)) {
    return Error{ErrorCode::kInvalidArgument, "calibration: the depth image does not match the intrinsics' size"};
  }
  if (target.columns < 2 || target.rows < 2 || !(target.spacing_m > 0.0) || !(target.hole_diameter_m > 0.0) ||
      target.hole_diameter_m >= target.spacing_m) {
    return Error{ErrorCode::kInvalidArgument, "calibration: the board needs at least 2 x 2 holes, smaller than their spacing"};
  }
  const auto at = [W](int u, int v) { return static_cast<std::size_t>(v) * static_cast<std::size_t>(W) + static_cast<std::size_t>(u); };

  // 1. The board's plane: the nearest depth window holding min_board_share of the valid pixels.
  const int bins = static_cast<int>((kMaxDepth - kMinDepth) / kHistBin) + 1;
  std::vector<int> hist(static_cast<std::size_t>(bins), 0);
  int valid = 0;
  for (const float z : depth) {
    if (z < kMinDepth || z >= kMaxDepth) continue;
    ++hist[static_cast<std::size_t>((z - kMinDepth) / kHistBin)];
    ++valid;
  }
  if (valid == 0) return not_found("calibration: the recording has no depth in 0.3-5 m");
  std::vector<int> window(static_cast<std::size_t>(bins), 0);
  for (int b = 0; b < bins; ++b) {
    for (int k = b; k < std::min(bins, b + kHistWindow); ++k) window[static_cast<std::size_t>(b)] += hist[static_cast<std::size_t>(k)];
  }
  const double need = params.min_board_share * valid;
  int first = -1;
  for (int b = 0; b < bins && first < 0; ++b) {
    if (window[static_cast<std::size_t>(b)] >= need) first = b;
  }
  if (first < 0) return not_found("calibration: no surface holds a tenth of the image: is the board in view?");
  int best = first;  // the fullest window among those overlapping the first
  for (int b = first; b < std::min(bins, first + kHistWindow); ++b) {
    if (window[static_cast<std::size_t>(b)] > window[static_cast<std::size_t>(best)]) best = b;
  }
  const double z_lo = kMinDepth + best * kHistBin, z_hi = z_lo + kHistWindow * kHistBin;
  std::vector<Vec3> cloud(depth.size(), Vec3::Zero());  // each pixel's point (z = 0: no data)
  std::vector<Vec3> pts;
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const double z = depth[at(u, v)];
      if (z <= 0.0) continue;
      cloud[at(u, v)] = K.backproject(u, v, z);
      if (z >= z_lo && z < z_hi) pts.push_back(cloud[at(u, v)]);
    }
  }
  Plane plane = fit_plane(pts);
  double rms = 0.0, band = params.plane_band_m;
  for (int it = 0; it < 5; ++it) {
    const double thr = std::max(band, 3.0 * rms);
    std::vector<Vec3> in;
    for (const Vec3& p : cloud) {
      if (p.z() > 0.0 && std::abs(plane.distance(p)) < (it == 0 ? 0.02 : thr)) in.push_back(p);
    }
    if (in.size() < 3 || static_cast<double>(in.size()) < need) {
      return not_found("calibration: the nearest large surface is not flat: is the board nearer than anything else?");
    }
    plane = fit_plane(in);
    double ss = 0.0;
    for (const Vec3& p : in) ss += plane.distance(p) * plane.distance(p);
    rms = std::sqrt(ss / static_cast<double>(in.size()));
  }
  const double thr = std::max(band, 3.0 * rms);

  // 2. The holes: enclosed regions off the plane.
  std::vector<std::uint8_t> board(depth.size(), 0);
  int board_pixels = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (cloud[i].z() > 0.0 && std::abs(plane.distance(cloud[i])) < thr) {
      board[i] = 1;
      ++board_pixels;
    }
  }
  const auto ray = [&K](double u, double v) { return Vec3((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0); };
  const auto on_plane = [&](double u, double v) {
    const Vec3 r = ray(u, v);
    return Vec3(r * (plane.d / plane.n.dot(r)));
  };
  std::vector<std::uint8_t> seen(depth.size(), 0);
  std::vector<int> stack;
  BoardCalibration out;
  const double hole_area_m2 = std::numbers::pi * 0.25 * target.hole_diameter_m * target.hole_diameter_m;
  for (int v0 = 0; v0 < H; ++v0) {
    for (int u0 = 0; u0 < W; ++u0) {
      if (board[at(u0, v0)] || seen[at(u0, v0)]) continue;
      double su = 0.0, sv = 0.0;
      int n = 0;
      bool border = false;
      stack.assign(1, static_cast<int>(at(u0, v0)));
      seen[at(u0, v0)] = 1;
      while (!stack.empty()) {
        const int i = stack.back();
        stack.pop_back();
        const int u = i % W, v = i / W;
        su += u;
        sv += v;
        ++n;
        border = border || u == 0 || v == 0 || u == W - 1 || v == H - 1;
        const int nb[4][2] = {{u - 1, v}, {u + 1, v}, {u, v - 1}, {u, v + 1}};
        for (const auto& q : nb) {
          if (q[0] < 0 || q[1] < 0 || q[0] >= W || q[1] >= H) continue;
          const std::size_t j = at(q[0], q[1]);
          if (board[j] || seen[j]) continue;
          seen[j] = 1;
          stack.push_back(static_cast<int>(j));
        }
      }
      if (border) continue;
      BoardHole h;
      h.u = su / n;
      h.v = sv / n;
      h.pixels = n;
      h.centre_cam = on_plane(h.u, h.v);
      const Vec3 r = ray(h.u, h.v).normalized();
      const double z = h.centre_cam.z();
      const double expected = hole_area_m2 * K.fx * K.fy / (z * z) * std::abs(plane.n.dot(r)) / r.z();
      if (n >= params.min_hole_area * expected && n <= params.max_hole_area * expected) out.holes.push_back(h);
    }
  }
  const int found = static_cast<int>(out.holes.size());
  if (found < params.min_holes) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "calibration: %d hole(s) of %.0f mm found on the board, at least %d needed", found,
                  target.hole_diameter_m * 1e3, params.min_holes);
    return not_found(buf);
  }

  // 3. The grid: in-plane coordinates, the lattice's rotation, indices.
  Vec3 c = Vec3::Zero();
  for (const BoardHole& h : out.holes) c += h.centre_cam;
  c /= found;
  const Vec3 e1 = (Vec3::UnitX() - Vec3::UnitX().dot(plane.n) * plane.n).normalized(), e2 = plane.n.cross(e1);
  std::vector<Vec2> q(static_cast<std::size_t>(found));
  for (int i = 0; i < found; ++i) {
    const Vec3 d = out.holes[static_cast<std::size_t>(i)].centre_cam - c;
    q[static_cast<std::size_t>(i)] = Vec2(d.dot(e1), d.dot(e2));
  }
  double s4 = 0.0, c4 = 0.0;
  int origin = 0;
  for (int i = 0; i < found; ++i) {
    int nn = -1;
    for (int j = 0; j < found; ++j) {
      if (j != i && (nn < 0 || (q[static_cast<std::size_t>(j)] - q[static_cast<std::size_t>(i)]).squaredNorm() <
                                   (q[static_cast<std::size_t>(nn)] - q[static_cast<std::size_t>(i)]).squaredNorm())) {
        nn = j;
      }
    }
    const Vec2 d = q[static_cast<std::size_t>(nn)] - q[static_cast<std::size_t>(i)];
    const double phi = std::atan2(d.y(), d.x());
    s4 += std::sin(4.0 * phi);
    c4 += std::cos(4.0 * phi);
    if (q[static_cast<std::size_t>(i)].squaredNorm() < q[static_cast<std::size_t>(origin)].squaredNorm()) origin = i;
  }
  const double theta = 0.25 * std::atan2(s4, c4), ct = std::cos(theta), st = std::sin(theta);
  int min_a = 0, max_a = 0, min_b = 0, max_b = 0;
  for (int i = 0; i < found; ++i) {
    const Vec2 d = q[static_cast<std::size_t>(i)] - q[static_cast<std::size_t>(origin)];
    const Vec2 g(ct * d.x() + st * d.y(), -st * d.x() + ct * d.y());
    BoardHole& h = out.holes[static_cast<std::size_t>(i)];
    h.column = static_cast<int>(std::lround(g.x() / target.spacing_m));
    h.row = static_cast<int>(std::lround(g.y() / target.spacing_m));
    if ((g - target.spacing_m * Vec2(h.column, h.row)).norm() > 0.3 * target.spacing_m) {
      return not_found("calibration: the holes do not lie on a grid of the given spacing: is --spacing-mm the board's?");
    }
    min_a = std::min(min_a, h.column);
    max_a = std::max(max_a, h.column);
    min_b = std::min(min_b, h.row);
    max_b = std::max(max_b, h.row);
    for (int j = 0; j < i; ++j) {
      if (out.holes[static_cast<std::size_t>(j)].column == h.column && out.holes[static_cast<std::size_t>(j)].row == h.row) {
        return not_found("calibration: two holes on one grid place: is --spacing-mm the board's?");
      }
    }
  }
  const int span_long = std::max(max_a - min_a, max_b - min_b) + 1, span_short = std::min(max_a - min_a, max_b - min_b) + 1;
  if (span_short < 2) return not_found("calibration: the holes found lie in one row: hold the whole board in view");
  if (span_long > std::max(target.columns, target.rows) || span_short > std::min(target.columns, target.rows)) {
    return not_found("calibration: the holes span more places than the board has: is --spacing-mm the board's?");
  }

  // 4. The scales from every pair's length.
  std::vector<Pair> pairs;
  for (int i = 0; i < found; ++i) {
    for (int j = 0; j < i; ++j) {
      const BoardHole &a = out.holes[static_cast<std::size_t>(i)], &b = out.holes[static_cast<std::size_t>(j)];
      const double L = target.spacing_m * std::hypot(a.column - b.column, a.row - b.row);
      pairs.push_back(Pair{i, j, a.centre_cam - b.centre_cam, L});
    }
  }
  double sx = 1.0, sy = 1.0;
  if (!solve_scales(pairs, -1, &sx, &sy)) return Error{ErrorCode::kNumerical, "calibration: the holes' pairs do not fix both focal lengths"};
  if (std::abs(sx - 1.0) > kMaxScaleError || std::abs(sy - 1.0) > kMaxScaleError) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "calibration: the focal lengths would change by %+.1f %% and %+.1f %% (more than 10 %%): is --spacing-mm the board's?",
                  (sx - 1.0) * 100.0, (sy - 1.0) * 100.0);
    return not_found(buf);
  }
  double mx = 0.0, my = 0.0;
  std::vector<double> jx, jy;
  for (int k = 0; k < found; ++k) {
    double ax = 0.0, ay = 0.0;
    if (!solve_scales(pairs, k, &ax, &ay)) return Error{ErrorCode::kNumerical, "calibration: a hole alone fixes a focal length (jackknife)"};
    jx.push_back(ax);
    jy.push_back(ay);
    mx += ax / found;
    my += ay / found;
  }
  double vx = 0.0, vy = 0.0;
  for (int k = 0; k < found; ++k) {
    vx += (jx[static_cast<std::size_t>(k)] - mx) * (jx[static_cast<std::size_t>(k)] - mx);
    vy += (jy[static_cast<std::size_t>(k)] - my) * (jy[static_cast<std::size_t>(k)] - my);
  }
  out.declared = K;
  out.calibrated = K;
  out.calibrated.fx = K.fx * sx;
  out.calibrated.fy = K.fy * sy;
  out.scale_x = sx;
  out.scale_y = sy;
  out.scale_x_se = std::sqrt(vx * (found - 1) / found);
  out.scale_y_se = std::sqrt(vy * (found - 1) / found);
  out.holes_expected = target.columns * target.rows;
  out.holes_found = found;
  out.pairs = static_cast<int>(pairs.size());
  out.board_distance_m = c.z();
  out.board_tilt_deg = std::acos(std::min(1.0, std::abs(plane.n.z()))) * 180.0 / std::numbers::pi;
  out.plane_rms_m = rms;
  out.board_pixels = board_pixels;
  out.spacing_rms_declared_m = spacing_rms(pairs, 1.0, 1.0);
  out.spacing_rms_calibrated_m = spacing_rms(pairs, sx, sy);
  return out;
}

}  // namespace fm::calib
