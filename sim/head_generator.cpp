#include "sim/head_generator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <span>
#include <utility>

#include "algo/core/assert.h"

// The skin is the zero set of a smooth distance-like field (as in simple_head): a smooth union
// of ellipsoids (skull, lower face, shoulder yoke) and a tube (neck), minus Gaussian reliefs
// (face features, ears, jaw angles) and a soft-tissue layer that grows with fat.
//
// The mesh does not use rays from one centre (the shoulders are not star-shaped seen from the
// head). Instead each half-plane through the vertical axis at azimuth psi cuts the skin in one
// curve, the meridian, from the crown to the bottom cut; it is traced by predictor-corrector
// continuation. A vertex is (u, phi): the point at fraction u of the meridian's arc length on
// azimuth phi (interpolated between traced meridians, then projected onto the skin within its
// half-plane). The (u, phi) of every vertex and the faces come from one template built once
// from the mean head, so every head has the same topology and vertex i is the same
// anatomical point. Left and right are mirror images: only psi in [0, pi] is traced.
// Everything is built at unit stature and scaled at the end.

namespace fm::sim {
namespace {

constexpr double kPi = std::numbers::pi;

struct P3 {
  double x = 0.0, y = 0.0, z = 0.0;
};
P3 operator-(P3 a, P3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
double norm(P3 a) { return std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z); }

double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

// Polynomial smooth minimum [Quilez]: a C1 fillet of width k between two distance fields.
double smin(double a, double b, double k) {
  const double h = std::clamp(0.5 + 0.5 * (b - a) / k, 0.0, 1.0);
  return b + (a - b) * h - k * h * (1.0 - h);
}
double smax(double a, double b, double k) { return -smin(-a, -b, k); }

// Gaussians are cut off beyond 6 sd: exp(-18) is below 1e-7 of the amplitude, far below a
// micrometre, and skipping them keeps the field cheap away from each feature.
constexpr double kGaussCutoff = 18.0;

double gauss_q(double q) { return q > kGaussCutoff ? 0.0 : std::exp(-q); }

double gauss2(double dx, double dy, double sx, double sy) {
  return gauss_q(0.5 * (dx * dx / (sx * sx) + dy * dy / (sy * sy)));
}

double gauss3(P3 d, P3 s) {
  return gauss_q(0.5 * (d.x * d.x / (s.x * s.x) + d.y * d.y / (s.y * s.y) + d.z * d.z / (s.z * s.z)));
}

// ---- Identity ----

// (x + 0.5) / 2^32: never 0 or 1, the same on every platform and standard library.
double uniform01(std::mt19937& rng) { return (static_cast<double>(rng()) + 0.5) / 4294967296.0; }

// Box-Muller from two raw draws (only the cosine branch, so each normal costs two draws),
// clipped to +-2.5 sd so that no identity is a caricature.
double clipped_normal(std::mt19937& rng) {
  const double u1 = uniform01(rng), u2 = uniform01(rng);
  return std::clamp(std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2), -2.5, 2.5);
}

// A factor around `mean` with relative sd `sd`.
double factor(std::mt19937& rng, double mean, double sd) { return mean * (1.0 + sd * clipped_normal(rng)); }

}  // namespace

HeadIdentity draw_identity(Sex sex, std::uint32_t identity_seed) {
  std::mt19937 rng(identity_seed);
  const bool male = sex == Sex::kMale;
  HeadIdentity id;
  // Adult interpupillary distance (Dodgson 2004): female 61.7 mm, male 64 mm, sd 3.5 mm.
  id.ipd_m = std::clamp(((male ? 64.0 : 61.7) + 4.2 * clipped_normal(rng)) * 1e-3, 0.052, 0.076);
  // Male faces: larger, longer nose, stronger brow, wider jaw, more prominent chin.
  id.nose_length = factor(rng, male ? 1.05 : 1.0, 0.12);
  id.nose_projection = factor(rng, male ? 1.08 : 1.0, 0.16);
  id.nose_width = factor(rng, male ? 1.06 : 1.0, 0.12);
  id.chin_projection = factor(rng, male ? 1.3 : 1.0, 0.30);
  id.chin_height = factor(rng, male ? 1.04 : 1.0, 0.05);
  id.jaw_width = factor(rng, male ? 1.06 : 1.0, 0.05);
  id.cheek_fullness = factor(rng, 1.0, 0.25);
  id.brow_ridge = factor(rng, male ? 1.7 : 1.0, 0.35);
  id.face_height = factor(rng, male ? 1.02 : 1.0, 0.06);
  id.face_width = factor(rng, 1.0, 0.04);
  id.head_length = factor(rng, 1.0, 0.03);
  id.stature = factor(rng, male ? 1.07 : 1.0, 0.025);
  id.socket_depth = factor(rng, 1.0, 0.1);
  id.eyeball_prominence = factor(rng, 1.0, 0.15);
  id.eye_height_diff_m = 0.001 * clipped_normal(rng);
  id.nose_shift_m = 0.001 * clipped_normal(rng);
  id.chin_shift_m = 0.0012 * clipped_normal(rng);
  id.eye_opening_m = 0.0095 * (1.0 + 0.06 * clipped_normal(rng));
  id.canthal_tilt_rad = 0.05 + 0.02 * clipped_normal(rng);
  id.eye_recess_m = 0.002 * (1.0 + 0.1 * clipped_normal(rng));
  id.cornea_rise_m = 0.002 * (1.0 + 0.1 * clipped_normal(rng));
  return id;
}

namespace {

// ---- Anatomy at unit stature (metres) ----

// Ellipsoid-like blob with different semi-axes up/down and front/back, blended over a band so
// that the surface stays smooth.
struct Ellipsoid {
  P3 centre;
  double rx, ry_up, ry_down, rz_front, rz_back;
};

double blend_axis(double below, double above, double q, double band) {
  return below + (above - below) * smoothstep(-band, band, q);
}

// Distance approximation k0 (k0 - 1) / k1 [Quilez], close to Euclidean near the surface.
double ellipsoid_distance(const Ellipsoid& e, P3 p) {
  const P3 q = p - e.centre;
  const double ry = blend_axis(e.ry_down, e.ry_up, q.y, 0.03);
  const double rz = blend_axis(e.rz_back, e.rz_front, q.z, 0.03);
  const P3 a{q.x / e.rx, q.y / ry, q.z / rz};
  const P3 b{a.x / e.rx, a.y / ry, a.z / rz};
  const double k0 = norm(a), k1 = norm(b);
  if (k1 < 1e-12) return -std::min({e.rx, ry, rz});
  return k0 * (k0 - 1.0) / k1;
}

constexpr double kEyeY = 0.02;  // the eye line; the head centre is the origin

// Positions and sizes derived from an identity (unit stature, metres).
struct Anatomy {
  HeadIdentity id;
  double scale = 1.0;        // unit stature -> metres
  double eye_half_span = 0;  // half the IPD at unit stature
  double nose_root_y = 0, nose_tip_y = 0, upper_lip_y = 0, mouth_y = 0, lower_lip_y = 0;
  double sulcus_y = 0, chin_y = 0, cut_y = 0;
  double neck_rx = 0, neck_rz = 0, shoulder_rx = 0;
  Ellipsoid skull{}, lower_face{}, yoke{};
};

Anatomy make_anatomy(const HeadIdentity& id, Sex sex, double size) {
  const bool male = sex == Sex::kMale;
  Anatomy a;
  a.id = id;
  a.scale = size * id.stature;
  a.eye_half_span = 0.5 * id.ipd_m / a.scale;  // the IPD is the identity's, whatever the size
  const double fh = id.face_height, low = fh * id.chin_height;
  a.nose_root_y = kEyeY + 0.005;
  a.nose_tip_y = kEyeY - 0.040 * fh * id.nose_length;
  a.upper_lip_y = kEyeY - 0.063 * fh;
  a.mouth_y = kEyeY - 0.069 * fh;
  a.lower_lip_y = kEyeY - 0.075 * fh;
  a.sulcus_y = kEyeY - 0.085 * low;
  a.chin_y = kEyeY - 0.095 * low;
  a.cut_y = a.chin_y - 0.17;
  a.neck_rx = male ? 0.058 : 0.052;
  a.neck_rz = male ? 0.055 : 0.050;
  a.shoulder_rx = male ? 0.175 : 0.158;
  const double width = id.face_width;
  a.skull = {{0.0, 0.025, -0.005}, 0.074 * (0.5 + 0.5 * width), 0.105, 0.095, 0.092, 0.100 * id.head_length};
  a.lower_face = {{0.0, kEyeY - 0.065 * fh, 0.02}, 0.058 * width * id.jaw_width, 0.060 * fh, 0.052 * low,
                  0.075, 0.05};
  // The yoke's equator lies just below the cut, so the cut meets near-vertical sides.
  a.yoke = {{0.0, a.cut_y - 0.005, -0.02}, a.shoulder_rx, 0.10, 0.10, 0.10, 0.09};
  return a;
}

// Soft tissue at fat = 1 (metres).
constexpr double kNeckFat = 0.010, kYokeFat = 0.010;

// Neck: elliptic tube around a vertical axis behind the face. Inside the skull it narrows and
// ends smoothly, far from the skin; it ends inside the yoke below the cut.
double neck_distance(const Anatomy& a, P3 p, double extra) {
  constexpr double kCentreZ = -0.018, kTopY = 0.03;
  const double narrow = 1.0 - 0.4 * smoothstep(-0.03, kTopY, p.y);
  const double rx = a.neck_rx * narrow + extra, rz = a.neck_rz * narrow + extra;
  const double ax = p.x / rx, az = (p.z - kCentreZ) / rz;
  const double k0 = std::hypot(ax, az), k1 = std::hypot(ax / rx, az / rz);
  const double tube = k1 < 1e-12 ? -rz : k0 * (k0 - 1.0) / k1;
  return std::max(smax(tube, p.y - kTopY, 0.02), a.yoke.centre.y - p.y);
}

// Peripheral soft tissue (besides neck and yoke): double chin, jowls, jaw line and cheeks.
// Nearly nothing reaches the nose, eyes and lips, so the landmarks stay put.
double fat_thickness(const Anatomy& a, P3 p) {
  const double ax = std::abs(p.x);
  double t = 0.014 * gauss3({p.x, p.y - (a.chin_y - 0.028), p.z - 0.035}, {0.030, 0.015, 0.025});
  t += 0.009 * gauss3({ax - 0.045, p.y - (a.chin_y + 0.005), p.z - 0.045}, {0.018, 0.018, 0.025});
  t += 0.006 * gauss3({ax - 0.050, p.y - (a.chin_y - 0.005), p.z - 0.010}, {0.012, 0.014, 0.030});
  t += 0.008 * gauss3({ax - 0.052, p.y - (kEyeY - 0.050), p.z - 0.055}, {0.016, 0.018, 0.020});
  // Nasolabial cheek, beside the mouth: the AB path of the paper's 1.6/1.6 runs over it, while
  // its end points (on the lateral cheeks) stay put, so AB grows with fat.
  t += 0.005 * gauss3({ax - 0.040, p.y - (kEyeY - 0.055), p.z - 0.075}, {0.010, 0.012, 0.015});
  return t;
}

// Nose: a ridge from the nasion to the tip, falling off under the tip towards the upper lip.
// Height and width rise along the dorsum as S-curves with zero slope at both ends.
double nose_relief(const Anatomy& a, double x, double y) {
  const double root_h = 0.004, tip_h = 0.025 * a.id.nose_projection, w = a.id.nose_width;
  double height = 0.0, width = 0.0;
  if (y > a.nose_root_y) {
    height = root_h * gauss2(0.0, y - a.nose_root_y, 1.0, 0.008);
    width = 0.006 * w;
  } else if (y > a.nose_tip_y) {
    const double t = (a.nose_root_y - y) / (a.nose_root_y - a.nose_tip_y);
    height = root_h + (tip_h - root_h) * (0.5 - 0.5 * std::cos(kPi * t));
    width = (0.006 + 0.006 * smoothstep(0.0, 1.0, t)) * w;
  } else {
    height = tip_h * gauss2(0.0, y - a.nose_tip_y, 1.0, 0.007);
    width = 0.012 * w;
  }
  const double ala = 0.005 * gauss2(std::abs(x) - 0.015 * w, y - (a.nose_tip_y - 0.007), 0.006 * w, 0.005);
  return height * gauss2(x, 0.0, width, 1.0) + ala;
}

double eye_relief(const Anatomy& a, double x, double y) {
  const double ax = std::abs(x), h = a.eye_half_span;
  const double socket = -0.009 * a.id.socket_depth * gauss2(ax - (h + 0.0005), y - (kEyeY - 0.001), 0.016, 0.012);
  const double eyeball = 0.004 * a.id.eyeball_prominence * gauss2(ax - h, y - kEyeY, 0.009, 0.008);  // the closed lid
  // The eye opening: an almond (half length 0.23 IPD, height eye_opening) recessed between the
  // lids, and the cornea in it.
  const double u = ax - h, v = y - kEyeY - a.id.canthal_tilt_rad * u, half_w = 0.23 * 2.0 * h;
  const double t = std::clamp(u / half_w, -1.0, 1.0), half_h = 0.5 * a.id.eye_opening_m * std::pow(1.0 - t * t, 0.7);
  const double inside = std::max(std::abs(v) - half_h, std::abs(u) - half_w);  // < 0 in the opening
  // (Deepest in the middle, nothing at the corners, margins 2 mm wide: a recess that varies faster
  // than the surface's slope where the side of the head turns away folds the skin.)
  const double opening = -a.id.eye_recess_m * (1.0 - t * t) * (1.0 - smoothstep(-0.002, 0.002, inside)) +
                         a.id.cornea_rise_m * gauss2(u, v, 0.0045, 0.004);
  const double brow = 0.004 * a.id.brow_ridge * gauss2(x, y - (kEyeY + 0.015), 0.030, 0.007);
  const double cheekbone =
      0.005 * a.id.cheek_fullness * gauss2(ax - 0.045 * a.id.face_width, y - (kEyeY - 0.025), 0.015, 0.012);
  return socket + eyeball + opening + brow + cheekbone;
}

double mouth_chin_relief(const Anatomy& a, double x, double y) {
  const double upper_lip = 0.004 * gauss2(x, y - a.upper_lip_y, 0.016, 0.005);
  const double lower_lip = 0.004 * gauss2(x, y - a.lower_lip_y, 0.014, 0.005);
  const double mouth_line = -0.0015 * gauss2(x, y - a.mouth_y, 0.020, 0.0015);
  const double sulcus = -0.005 * gauss2(x, y - a.sulcus_y, 0.016, 0.005);  // mentolabial groove
  const double chin = 0.007 * a.id.chin_projection * gauss2(x, y - (a.chin_y - 0.006), 0.014, 0.009);
  return upper_lip + lower_lip + mouth_line + sulcus + chin;
}

// Outward relief of the face, only on the front of the head.
double face_relief(const Anatomy& a, P3 p) {
  const double front = smoothstep(0.03, 0.06, p.z);
  if (front <= 0.0) return 0.0;
  return front * (nose_relief(a, p.x, p.y) + eye_relief(a, p.x, p.y) + mouth_chin_relief(a, p.x, p.y));
}

// Ears (rough bumps on the sides of the skull) and the angles of the jaw.
double side_relief(const Anatomy& a, P3 p) {
  const double ax = std::abs(p.x);
  const double ear_x = 0.0726 * (0.5 + 0.5 * a.id.face_width);
  const double ear = 0.012 * gauss3({ax - ear_x, p.y - (kEyeY - 0.012), p.z + 0.012}, {0.007, 0.022, 0.011});
  const double jaw_x = 0.050 * a.id.face_width * a.id.jaw_width;
  const double jaw = 0.004 * a.id.jaw_width *
                     gauss3({ax - jaw_x, p.y - (kEyeY - 0.085 * a.id.face_height), p.z + 0.002}, {0.010, 0.012, 0.015});
  return ear + jaw;
}

struct HeadField {
  Anatomy a;
  double fat = 0.0;
  double operator()(P3 p) const {
    const double head = smin(ellipsoid_distance(a.skull, p), ellipsoid_distance(a.lower_face, p), 0.02);
    const double neck = neck_distance(a, p, fat * kNeckFat);
    const double yoke = ellipsoid_distance(a.yoke, p) - fat * kYokeFat;
    const double body = smin(smin(head, neck, 0.02), yoke, 0.045);
    return body - side_relief(a, p) - fat * fat_thickness(a, p) - face_relief(a, p);
  }
};

// ---- Meridians: the skin in the half-plane at azimuth psi, in (rho, y) ----

struct HalfPlane {
  double s, c;  // sin psi, cos psi
  P3 at(double rho, double y) const { return {rho * s, y, rho * c}; }
};

struct Q2 {
  double r = 0.0, y = 0.0;
};

struct Plane2 {
  const HeadField& field;
  HalfPlane h;
  double f(Q2 q) const { return field(h.at(q.r, q.y)); }
  Q2 grad(Q2 q) const {
    constexpr double e = 1e-6;
    return {(f({q.r + e, q.y}) - f({q.r - e, q.y})) / (2.0 * e), (f({q.r, q.y + e}) - f({q.r, q.y - e})) / (2.0 * e)};
  }
  // Newton steps along a fixed gradient g (a chord method: cheap, converges linearly at a rate
  // given by how far g is from the true gradient, which is tiny after a short step).
  Q2 project(Q2 q, Q2 g, int iterations) const {
    const double g2 = g.r * g.r + g.y * g.y;
    for (int it = 0; it < iterations; ++it) {
      const double v = f(q);
      q = {q.r - v * g.r / g2, q.y - v * g.y / g2};
    }
    return q;
  }
};

// Root of fn in [lo, hi] with fn(lo) < 0 < fn(hi): Illinois regula falsi to about 1e-12.
template <typename Fn>
double solve_bracketed(const Fn& fn, double lo, double hi) {
  double flo = fn(lo), fhi = fn(hi);
  FM_ASSERT(flo <= 0.0 && fhi >= 0.0, "head_generator: root not bracketed");
  int side = 0;
  for (int it = 0; it < 200 && hi - lo > 1e-12; ++it) {
    const double x = hi - fhi * (hi - lo) / (fhi - flo), fx = fn(x);
    if (fx == 0.0) return x;
    if (fx > 0.0) {
      hi = x;
      fhi = fx;
      if (side == 1) flo *= 0.5;  // the same end moved twice: halve the other's weight
      side = 1;
    } else {
      lo = x;
      flo = fx;
      if (side == -1) fhi *= 0.5;
      side = -1;
    }
  }
  return 0.5 * (lo + hi);
}

// First skin crossing walking outward from `from` (inside) in steps of `step`.
template <typename Fn>
double first_crossing(const Fn& fn, double from, double step, double limit) {
  double lo = from;
  FM_ASSERT(fn(lo) < 0.0, "head_generator: search starts outside the head");
  while (fn(lo + step) < 0.0) {
    lo += step;
    FM_ASSERT(lo < limit, "head_generator: search leaves the head nowhere");
  }
  return solve_bracketed(fn, lo, lo + step);
}

struct Meridian {
  std::vector<Q2> q;
  std::vector<double> s;  // cumulative chord length from the crown
};

Q2 unit_tangent(Q2 g, Q2 previous) {
  const double n = std::hypot(g.r, g.y);
  Q2 t{g.y / n, -g.r / n};
  if (t.r * previous.r + t.y * previous.y < 0.0) t = {-t.r, -t.y};
  return t;
}

constexpr double kTraceStep = 0.0008;  // metres; halved where the meridian turns sharply

// Traces the meridian from the crown (rho = 0) to the cut y = cut_y by continuation: a
// tangent step, then projection back onto the skin.
Meridian trace_meridian(const HeadField& field, double psi, double cut_y) {
  const Plane2 pl{field, {std::sin(psi), std::cos(psi)}};
  const double crown_y = first_crossing([&](double y) { return pl.f({0.0, y}); }, 0.0, 0.005, 0.3);
  Meridian m{{Q2{0.0, crown_y}}, {0.0}};
  Q2 p = m.q.back(), g = pl.grad(p), t{1.0, 0.0};
  t = unit_tangent(g, t);
  double h = kTraceStep;
  for (int step = 0; step < 20000; ++step) {
    Q2 q = pl.project({p.r + h * t.r, p.y + h * t.y}, g, 3);
    const Q2 gq = pl.grad(q), tq = unit_tangent(gq, t);
    if (t.r * tq.r + t.y * tq.y < std::cos(0.12) && h > 1e-5) {
      h *= 0.5;  // turning fast: retry with a shorter step
      continue;
    }
    if (q.y <= cut_y) {
      const double w = (p.y - cut_y) / (p.y - q.y), r0 = p.r + w * (q.r - p.r);
      const auto on_cut = [&](double r) { return pl.f({r, cut_y}); };
      q = {first_crossing(on_cut, 0.8 * r0, 0.02 * r0, 2.0 * r0), cut_y};
      m.s.push_back(m.s.back() + std::hypot(q.r - p.r, q.y - p.y));
      m.q.push_back(q);
      return m;
    }
    m.s.push_back(m.s.back() + std::hypot(q.r - p.r, q.y - p.y));
    m.q.push_back(q);
    p = q;
    g = gq;
    t = tq;
    h = std::min(kTraceStep, 2.0 * h);
  }
  FM_ASSERT(false, "head_generator: meridian does not reach the cut");
  return m;
}

// Point at fraction u of the meridian's length.
Q2 meridian_at(const Meridian& m, double u) {
  const double target = u * m.s.back();
  const auto it = std::upper_bound(m.s.begin(), m.s.end(), target);
  const std::size_t i = std::clamp<std::size_t>(static_cast<std::size_t>(it - m.s.begin()), 1, m.s.size() - 1);
  const double span = m.s[i] - m.s[i - 1];
  const double w = span > 0.0 ? std::clamp((target - m.s[i - 1]) / span, 0.0, 1.0) : 0.0;
  return {m.q[i - 1].r + w * (m.q[i].r - m.q[i - 1].r), m.q[i - 1].y + w * (m.q[i].y - m.q[i - 1].y)};
}

constexpr int kMeridians = 96;  // traced meridians over psi in [0, pi] (1.9 degrees apart)

struct Meridians {
  std::vector<Meridian> m;  // psi = pi * i / kMeridians, i = 0..kMeridians
  double cut_y = 0.0;
};

Meridians trace_all(const HeadField& field) {
  Meridians all{{}, field.a.cut_y};
  for (int i = 0; i <= kMeridians; ++i) all.m.push_back(trace_meridian(field, kPi * i / kMeridians, all.cut_y));
  return all;
}

// A vertex in the template: meridian fraction u, half-plane angle psi in [0, pi], side +-1.
struct VertexParam {
  double u, psi, side;
};

// Skin point of a vertex parameter: interpolated between the two nearest meridians, then
// projected onto the skin in its own half-plane (on the cut, along the cut only).
Vec3 skin_point(const HeadField& field, const Meridians& all, const VertexParam& v) {
  const double x = v.psi / kPi * kMeridians;
  const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(x), kMeridians - 1);
  const double w = x - static_cast<double>(i);
  const Q2 a = meridian_at(all.m[i], v.u), b = meridian_at(all.m[i + 1], v.u);
  Q2 q{a.r + w * (b.r - a.r), a.y + w * (b.y - a.y)};
  const Plane2 pl{field, {std::sin(v.psi), std::cos(v.psi)}};
  if (v.u >= 1.0) {
    const auto on_cut = [&](double r) { return pl.f({r, all.cut_y}); };
    q = {first_crossing(on_cut, 0.8 * q.r, 0.02 * q.r, 2.0 * q.r), all.cut_y};
  } else if (q.r > 0.0) {
    q = pl.project(q, pl.grad(q), 4);  // starts within a few micrometres: linear convergence suffices
  }
  const P3 p = pl.h.at(q.r, q.y);
  return {v.side * p.x, p.y, p.z};
}

// ---- The template: ring levels, vertex parameters and faces, from the mean head ----

struct Template {
  std::vector<VertexParam> params;  // vertex i
  std::vector<Face> faces;
  std::vector<PixelLabel> regions;  // vertex i, see template_vertex_regions()
};

constexpr double kEdge = 0.0013;  // target edge on the face, metres at unit stature

// Relative ring spacing along the front midline by height: fine from the forehead to below the
// chin (where the measurements live), coarser on the crown, the chest and the shoulders.
double ring_weight(double y_front, double chin_y) {
  const double crown = smoothstep(0.085, 0.115, y_front);
  const double chest = smoothstep(chin_y - 0.065, chin_y - 0.10, y_front);
  return 1.0 + 0.8 * crown + 1.6 * chest;
}

// Relative vertex spacing along a ring: 1 on the face, up to 2 on the back of the head.
double azimuth_weight(double psi) { return 1.0 + 1.0 * smoothstep(60.0 * kPi / 180.0, 120.0 * kPi / 180.0, psi); }

std::vector<double> ring_levels(const Meridian& front, double chin_y) {
  std::vector<double> weighted(front.s.size(), 0.0);
  for (std::size_t i = 1; i < weighted.size(); ++i) {
    const double y = 0.5 * (front.q[i].y + front.q[i - 1].y);
    weighted[i] = weighted[i - 1] + (front.s[i] - front.s[i - 1]) / ring_weight(y, chin_y);
  }
  const int rings = static_cast<int>(std::lround(weighted.back() / kEdge));
  std::vector<double> u;
  for (int k = 0; k <= rings; ++k) {
    const double target = weighted.back() * k / rings;
    const auto it = std::upper_bound(weighted.begin(), weighted.end(), target);
    const std::size_t i = std::clamp<std::size_t>(static_cast<std::size_t>(it - weighted.begin()), 1, weighted.size() - 1);
    const double span = weighted[i] - weighted[i - 1];
    const double w = span > 0.0 ? std::clamp((target - weighted[i - 1]) / span, 0.0, 1.0) : 0.0;
    u.push_back((front.s[i - 1] + w * (front.s[i] - front.s[i - 1])) / front.s.back());
  }
  u.back() = 1.0;  // exactly on the cut
  return u;
}

constexpr int kRingSamples = 192;  // samples of a half ring when placing its vertices

// Azimuths of one ring's vertices: the half ring psi in [0, pi] is sampled, each piece weighted
// by 1 / (local ring spacing x azimuth weight), so that triangles stay near-equilateral where
// the meridians fan out (shoulders) and coarser on the back; the other half mirrors it.
std::vector<VertexParam> ring_params(const HeadField& field, const Meridians& all, std::span<const double> u,
                                     std::size_t k) {
  std::vector<double> psi(kRingSamples + 1), weighted(kRingSamples + 1, 0.0);
  Vec3 prev = Vec3::Zero();
  for (std::size_t q = 0; q <= kRingSamples; ++q) {
    psi[q] = kPi * static_cast<double>(q) / kRingSamples;
    const Vec3 p = skin_point(field, all, {u[k], psi[q], 1.0});
    const Vec3 lo = skin_point(field, all, {u[k - 1], psi[q], 1.0});
    const Vec3 hi = skin_point(field, all, {u[std::min(k + 1, u.size() - 1)], psi[q], 1.0});
    const double spacing = (k + 1 < u.size() ? 0.5 * (hi - lo).norm() : (p - lo).norm()) * azimuth_weight(psi[q]);
    if (q > 0) weighted[q] = weighted[q - 1] + (p - prev).norm() / std::max(spacing, 1e-4);
    prev = p;
  }
  const int half = std::max(3, static_cast<int>(std::lround(weighted.back())));
  std::vector<VertexParam> ring;
  for (int j = 0; j <= half; ++j) {
    const double target = weighted.back() * j / half;
    const auto it = std::upper_bound(weighted.begin(), weighted.end(), target);
    const std::size_t i = std::clamp<std::size_t>(static_cast<std::size_t>(it - weighted.begin()), 1, weighted.size() - 1);
    const double span = weighted[i] - weighted[i - 1];
    const double w = span > 0.0 ? std::clamp((target - weighted[i - 1]) / span, 0.0, 1.0) : 0.0;
    ring.push_back({u[k], j == half ? kPi : psi[i - 1] + w * (psi[i] - psi[i - 1]), 1.0});
  }
  ring.front().psi = 0.0;
  for (int j = half - 1; j >= 1; --j) ring.push_back({u[k], ring[static_cast<std::size_t>(j)].psi, -1.0});
  return ring;
}

// Joins ring a (nearer the crown) to ring b, both starting at the front midline, always taking
// the shorter diagonal. Faces (a_i, b_j, b_j+1) and (a_i, b_j, a_i+1) face outwards because
// "down" x "towards +phi" is the outward normal in these coordinates.
void stitch_rings(const std::vector<Vec3>& pos, std::vector<Face>& faces, std::span<const VertexId> a,
                  std::span<const VertexId> b) {
  const std::size_t m = a.size(), n = b.size();
  const auto d2 = [&](VertexId p, VertexId q) { return (pos[ix(p)] - pos[ix(q)]).squaredNorm(); };
  std::size_t ia = m == 1 ? 1 : 0, ib = 0;  // a one-vertex ring (the crown) never advances
  while (ia < m || ib < n) {
    const VertexId ca = a[ia % m], na = a[(ia + 1) % m], cb = b[ib % n], nb = b[(ib + 1) % n];
    if (ia == m || (ib < n && d2(ca, nb) < d2(na, cb))) {
      faces.push_back({ca, cb, nb});
      ++ib;
    } else {
      faces.push_back({ca, cb, na});
      ++ia;
    }
  }
}

FaceLandmarks place_landmarks(const HeadField& field);

// Piecewise-linear y(phi) through (phi_deg, y) knots, constant beyond the ends.
double piecewise(std::span<const std::array<double, 2>> knots, double phi_deg) {
  if (phi_deg <= knots.front()[0]) return knots.front()[1];
  for (std::size_t i = 1; i < knots.size(); ++i) {
    if (phi_deg <= knots[i][0]) {
      const double w = (phi_deg - knots[i - 1][0]) / (knots[i][0] - knots[i - 1][0]);
      return knots[i - 1][1] + w * (knots[i][1] - knots[i - 1][1]);
    }
  }
  return knots.back()[1];
}

// The rule documented at template_vertex_regions(), on the mean head (unit stature).
PixelLabel vertex_region(const Anatomy& a, double chin_y, const Vec3& p) {
  const double phi = std::atan2(std::abs(p.x()), p.z()) * 180.0 / kPi;
  const std::array<std::array<double, 2>, 6> hair{{{0.0, kEyeY + 0.065},
                                                   {35.0, kEyeY + 0.065},
                                                   {75.0, kEyeY + 0.03},
                                                   {105.0, kEyeY + 0.03},
                                                   {135.0, chin_y + 0.015},
                                                   {180.0, chin_y + 0.015}}};
  const std::array<std::array<double, 2>, 4> jaw{
      {{30.0, chin_y - 0.012}, {90.0, chin_y + 0.01}, {135.0, chin_y + 0.015}, {180.0, chin_y + 0.015}}};
  if (p.y() > piecewise(hair, phi)) return PixelLabel::kHair;
  if (p.y() > piecewise(jaw, phi)) return PixelLabel::kFace;
  constexpr double kNeckCentreZ = -0.018, kMeanFat = 0.5;
  const double rx = a.neck_rx + kMeanFat * kNeckFat, rz = a.neck_rz + kMeanFat * kNeckFat;
  const double r = std::hypot(p.x() / rx, (p.z() - kNeckCentreZ) / rz);
  if (p.y() < chin_y - 0.12 || (p.y() < chin_y - 0.04 && r > 1.3)) return PixelLabel::kTorso;
  return PixelLabel::kNeck;
}

HeadField mean_field() {
  HeadIdentity id;
  id.ipd_m = 0.0617;
  id.eye_recess_m = id.cornea_rise_m = 0.0;  // the template's eyes closed: the same template as before open eyes
  return {make_anatomy(id, Sex::kFemale, 1.0), 0.5};
}

Template build_template() {
  const HeadField field = mean_field();
  const Meridians all = trace_all(field);
  const std::vector<double> u = ring_levels(all.m[0], field.a.chin_y);
  Template t;
  t.params.push_back({0.0, 0.0, 1.0});  // the crown
  std::vector<Vec3> pos{skin_point(field, all, t.params[0])};
  std::vector<VertexId> upper{0};
  for (std::size_t k = 1; k < u.size(); ++k) {
    std::vector<VertexId> ring;
    for (const VertexParam& v : ring_params(field, all, u, k)) {
      t.params.push_back(v);
      pos.push_back(skin_point(field, all, v));
      ring.push_back(static_cast<VertexId>(pos.size() - 1));
    }
    stitch_rings(pos, t.faces, upper, ring);
    upper = std::move(ring);
  }
  const double chin_y = place_landmarks(field).chin.y();
  t.regions.reserve(pos.size());
  for (const Vec3& p : pos) t.regions.push_back(vertex_region(field.a, chin_y, p));
  return t;
}

// Built once per process (thread-safe initialisation); never changes afterwards.
const Template& mesh_template() {
  static const Template kTemplate = build_template();
  return kTemplate;
}

// ---- Landmarks ----

// Skin point on the line through (x, y) parallel to +z, walking out from z = 0 (inside).
double skin_z(const HeadField& field, double x, double y) {
  return first_crossing([&](double z) { return field({x, y, z}); }, 0.0, 0.002, 0.3);
}

// Height of the most anterior midline skin point with y in [lo, hi]: a coarse scan, then
// golden-section refinement around the best sample.
double most_anterior_y(const HeadField& field, double lo, double hi) {
  constexpr int kScan = 60;
  const double step = (hi - lo) / kScan;
  double best = lo, best_z = skin_z(field, 0.0, lo);
  for (int i = 1; i <= kScan; ++i) {
    const double y = lo + step * i, z = skin_z(field, 0.0, y);
    if (z > best_z) {
      best = y;
      best_z = z;
    }
  }
  double a = std::max(lo, best - step), b = std::min(hi, best + step);
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  for (int it = 0; it < 50; ++it) {
    const double c = b - g * (b - a), d = a + g * (b - a);
    if (skin_z(field, 0.0, c) > skin_z(field, 0.0, d)) {
      b = d;
    } else {
      a = c;
    }
  }
  return 0.5 * (a + b);
}

FaceLandmarks place_landmarks(const HeadField& field) {
  const Anatomy& a = field.a;
  const double h = a.eye_half_span;
  const double nose_y = most_anterior_y(field, a.nose_tip_y - 0.012, a.nose_tip_y + 0.012);
  // Below the mentolabial groove, so that the lower lip (often more anterior) is never taken.
  const double chin_y = most_anterior_y(field, a.chin_y - 0.015, a.sulcus_y);
  FaceLandmarks lm;
  lm.left_eye = {h, kEyeY, skin_z(field, h, kEyeY)};
  lm.right_eye = {-h, kEyeY, skin_z(field, -h, kEyeY)};
  lm.nose_tip = {0.0, nose_y, skin_z(field, 0.0, nose_y)};
  lm.chin = {0.0, chin_y, skin_z(field, 0.0, chin_y)};
  return lm;
}

// Moves the front-midline vertex nearest to the nose tip onto it (along the midline, by less
// than half a ring step), so that the most anterior point of the skin is a mesh vertex: the
// chord error at the tip (radius of curvature of a few millimetres) is otherwise close to
// 0.1 mm. Which vertex moves depends on the nose; the faces do not.
void make_vertex_at(TriMesh& mesh, const Template& t, const Vec3& tip) {
  std::size_t best = t.params.size();
  for (std::size_t v = 0; v < t.params.size(); ++v) {
    if (t.params[v].psi != 0.0 || t.params[v].u == 0.0) continue;
    if (best == t.params.size() || (mesh.vertices[v] - tip).norm() < (mesh.vertices[best] - tip).norm()) best = v;
  }
  FM_ASSERT(best < t.params.size(), "head_generator: no midline vertex");
  mesh.vertices[best] = tip;
}

// Left-right asymmetry as a smooth displacement of the finished head (metres, final frame): the
// eyes up and down by half the height difference each (Gaussian of 15 mm around each eye), the
// nose and the chin sideways (25 mm around each). Small (a millimetre or two) and smooth, so
// the landmarks' definitions (most anterior points, the point in front of the eye) still hold
// at the displaced landmarks to well below 0.1 mm.
Vec3 asymmetry(const HeadIdentity& id, const FaceLandmarks& lm, const Vec3& p) {
  auto g = [](const Vec3& d, double s) { return std::exp(-0.5 * d.squaredNorm() / (s * s)); };
  Vec3 d = Vec3::Zero();
  d.y() += 0.5 * id.eye_height_diff_m * (g(p - lm.left_eye, 0.015) - g(p - lm.right_eye, 0.015));
  d.x() += id.nose_shift_m * g(p - lm.nose_tip, 0.025) + id.chin_shift_m * g(p - lm.chin, 0.025);
  return d;
}

}  // namespace

GeneratedHead generate_head(const HeadParams& p) {
  FM_ASSERT(p.fat >= 0.0 && p.fat <= 1.0 && p.size >= 0.5 && p.size <= 1.5, "generate_head: parameter out of range");
  const Template& t = mesh_template();
  const HeadIdentity id = draw_identity(p.sex, p.identity_seed);
  const HeadField field{make_anatomy(id, p.sex, p.size), p.fat};
  const Meridians all = trace_all(field);
  GeneratedHead head;
  head.mesh.vertices.reserve(t.params.size());
  for (const VertexParam& v : t.params) head.mesh.vertices.push_back(field.a.scale * skin_point(field, all, v));
  head.mesh.faces = t.faces;
  head.landmarks = place_landmarks(field);
  for (Vec3* l : {&head.landmarks.left_eye, &head.landmarks.right_eye, &head.landmarks.nose_tip, &head.landmarks.chin}) {
    *l *= field.a.scale;
  }
  make_vertex_at(head.mesh, t, head.landmarks.nose_tip);
  const FaceLandmarks rest = head.landmarks;
  for (Vec3& v : head.mesh.vertices) v += asymmetry(id, rest, v);
  for (Vec3* l : {&head.landmarks.left_eye, &head.landmarks.right_eye, &head.landmarks.nose_tip, &head.landmarks.chin}) {
    *l += asymmetry(id, rest, *l);
  }
  return head;
}

std::vector<GeneratedHead> fattening_series(const HeadParams& base, int steps) {
  FM_ASSERT(steps >= 2, "fattening_series: need at least two steps");
  std::vector<GeneratedHead> series;
  for (int i = 0; i < steps; ++i) {
    HeadParams p = base;
    p.fat = static_cast<double>(i) / (steps - 1);
    series.push_back(generate_head(p));
  }
  return series;
}

std::span<const PixelLabel> template_vertex_regions() { return mesh_template().regions; }

double interpupillary_distance(const FaceLandmarks& lm) { return (lm.left_eye - lm.right_eye).norm(); }

}  // namespace fm::sim
