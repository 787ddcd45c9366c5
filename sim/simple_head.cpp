#include "sim/simple_head.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <span>
#include <vector>

#include "algo/core/assert.h"

// The head is the zero set of a smooth distance-like field: a smooth union of ellipsoids (skull,
// lower face) and a vertical tube (neck), minus a "relief" of Gaussian bumps in front (nose, eye
// sockets, lips, chin) and a soft-tissue layer that grows with `fat`. The shape is star-shaped
// seen from kRayOrigin, so every surface point is found along one ray (alpha = angle from +y,
// phi = azimuth from +z towards +x). Vertices sit on rings of constant meridian arc-length
// fraction u from the crown (u = 0) to the neck cut (u = 1), spaced along each ring by arc
// length, which keeps triangles close to equilateral; consecutive rings are stitched by a
// shortest-diagonal zipper. Everything is built at scale 1 and scaled at the end.

namespace fm::sim {
namespace {

constexpr double kPi = std::numbers::pi;

struct P3 {
  double x = 0.0, y = 0.0, z = 0.0;
};
P3 operator+(P3 a, P3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
P3 operator-(P3 a, P3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
P3 operator*(double s, P3 a) { return {s * a.x, s * a.y, s * a.z}; }
double norm(P3 a) { return std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z); }
Vec3 to_vec(P3 a) { return {a.x, a.y, a.z}; }

// ---- Anatomy at scale 1 (metres). Adult proportions after Farkas' anthropometric norms. ----
constexpr double kEyeY = 0.02;           // eye line
constexpr double kEyeHalfSpan = 0.0315;  // half the interpupillary distance: 63 mm
constexpr double kNoseTipY = -0.02;      // pronasale, 40 mm below the eyes
constexpr double kChinY = -0.075;        // pogonion, 95 mm below the eyes
constexpr double kNeckCutY = kEyeY - 0.235;
constexpr P3 kRayOrigin{0.0, -0.005, 0.0};
constexpr double kFrontAzimuthWeight = 1.0, kBackAzimuthWeight = 2.2;  // relative vertex spacing

double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

// Polynomial smooth minimum [Quilez]: a C1 fillet of width k between two distance fields.
double smin(double a, double b, double k) {
  const double h = std::clamp(0.5 + 0.5 * (b - a) / k, 0.0, 1.0);
  return b + (a - b) * h - k * h * (1.0 - h);
}

double gauss2(double dx, double dy, double sx, double sy) {
  return std::exp(-0.5 * (dx * dx / (sx * sx) + dy * dy / (sy * sy)));
}

double gauss3(P3 d, P3 s) {
  return std::exp(-0.5 * (d.x * d.x / (s.x * s.x) + d.y * d.y / (s.y * s.y) + d.z * d.z / (s.z * s.z)));
}

// Ellipsoid-like blob with different semi-axes up/down and front/back, blended over a band so
// that the surface stays smooth (a hard switch at the equator shows as a crease in shading).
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

constexpr Ellipsoid kSkull{{0.0, 0.025, -0.005}, 0.074, 0.105, 0.095, 0.092, 0.100};
constexpr Ellipsoid kLowerFace{{0.0, -0.045, 0.02}, 0.056, 0.060, 0.062, 0.075, 0.050};

// Smooth maximum (intersection) of two distance fields, the mirror of smin.
double smax(double a, double b, double k) { return -smin(-a, -b, k); }

// Neck: elliptic tube around a vertical axis behind the face, `extra` metres thicker (soft
// tissue). Inside the skull it narrows and ends smoothly, far from the skin, so that neither
// its end nor its cap shows through the smooth union; it is capped hard well below the cut so
// that every downward ray meets the surface.
double neck_distance(P3 p, double extra) {
  constexpr double kCentreZ = -0.018, kRx = 0.059, kRz = 0.056, kTopY = 0.03;
  const double narrow = 1.0 - 0.4 * smoothstep(-0.03, kTopY, p.y);
  const double rx = kRx * narrow + extra, rz = kRz * narrow + extra;
  const double ax = p.x / rx, az = (p.z - kCentreZ) / rz;
  const double bx = ax / rx, bz = az / rz;
  const double k0 = std::hypot(ax, az), k1 = std::hypot(bx, bz);
  const double tube = k1 < 1e-12 ? -rz : k0 * (k0 - 1.0) / k1;
  return std::max(smax(tube, p.y - kTopY, 0.02), (kNeckCutY - 0.05) - p.y);
}

constexpr double kNeckFat = 0.008;  // neck radius gain at fat = 1

// Soft-tissue thickness at fat = 1 (metres) besides the neck: jowls, cheeks and a double chin,
// with nearly nothing on the nose, eyes and lips so that the landmarks stay put.
double fat_thickness(P3 p) {
  const double ax = std::abs(p.x);
  double t = 0.012 * gauss3({p.x, p.y + 0.100, p.z - 0.045}, {0.030, 0.015, 0.025});   // under the chin
  t += 0.008 * gauss3({ax - 0.045, p.y + 0.070, p.z - 0.045}, {0.018, 0.018, 0.025});  // jowls
  t += 0.007 * gauss3({ax - 0.050, p.y + 0.030, p.z - 0.060}, {0.016, 0.016, 0.020});  // cheeks
  return t;
}

// Nose: a ridge from the nasion to the tip, falling off under the tip towards the upper lip;
// narrow bridge, wider base. Height and width rise along the dorsum as S-curves with zero
// slope at both ends, so the profile is smooth: concave at the root, rounded at the tip.
double nose_relief(double x, double y) {
  constexpr double kRootY = 0.025, kRootHeight = 0.004, kTipHeight = 0.025;
  double height = 0.0, width = 0.0;
  if (y > kRootY) {
    height = kRootHeight * gauss2(0.0, y - kRootY, 1.0, 0.008);
    width = 0.006;
  } else if (y > kNoseTipY) {
    const double t = (kRootY - y) / (kRootY - kNoseTipY);
    const double rise = 0.5 - 0.5 * std::cos(kPi * t);
    height = kRootHeight + (kTipHeight - kRootHeight) * rise;
    width = 0.006 + 0.006 * smoothstep(0.0, 1.0, t);
  } else {
    height = kTipHeight * gauss2(0.0, y - kNoseTipY, 1.0, 0.007);
    width = 0.012;
  }
  const double ala = 0.005 * gauss2(std::abs(x) - 0.015, y + 0.027, 0.006, 0.005);  // nostril wings
  return height * gauss2(x, 0.0, width, 1.0) + ala;
}

double eye_relief(double x, double y) {
  const double ax = std::abs(x);
  const double socket = -0.009 * gauss2(ax - 0.032, y - (kEyeY - 0.001), 0.016, 0.012);
  const double eyeball = 0.004 * gauss2(ax - kEyeHalfSpan, y - kEyeY, 0.009, 0.008);  // closed lid
  const double brow = 0.004 * gauss2(x, y - (kEyeY + 0.015), 0.030, 0.007);
  const double cheekbone = 0.005 * gauss2(ax - 0.045, y + 0.005, 0.015, 0.012);
  return socket + eyeball + brow + cheekbone;
}

double mouth_chin_relief(double x, double y) {
  const double upper_lip = 0.004 * gauss2(x, y + 0.043, 0.016, 0.005);
  const double lower_lip = 0.004 * gauss2(x, y + 0.055, 0.014, 0.005);
  const double sulcus = -0.004 * gauss2(x, y + 0.065, 0.016, 0.005);  // mentolabial groove
  const double chin = 0.006 * gauss2(x, y - (kChinY - 0.003), 0.014, 0.010);
  return upper_lip + lower_lip + sulcus + chin;
}

// Outward relief of the face (metres), only on the front of the head.
double face_relief(P3 p) {
  const double front = smoothstep(0.03, 0.06, p.z);
  if (front <= 0.0) return 0.0;
  return front * (nose_relief(p.x, p.y) + eye_relief(p.x, p.y) + mouth_chin_relief(p.x, p.y));
}

enum class Detail { kBase, kFull };  // kBase: no face relief (smooth, for ring placement)

struct HeadField {
  double fat = 0.0;
  double operator()(P3 p, Detail d) const {
    const double head = smin(ellipsoid_distance(kSkull, p), ellipsoid_distance(kLowerFace, p), 0.02);
    const double body = smin(head, neck_distance(p, fat * kNeckFat), 0.02);
    const double skin = body - fat * fat_thickness(p);
    return d == Detail::kFull ? skin - face_relief(p) : skin;
  }
};

P3 ray_direction(double alpha, double phi) {
  return {std::sin(alpha) * std::sin(phi), std::cos(alpha), std::sin(alpha) * std::cos(phi)};
}

struct Bracket {
  double lo, flo, hi, fhi;  // f(lo) <= 0 <= f(hi)
};

// Walks from the guess in growing steps (the field is about a distance, so |f| is a good first
// step) until the surface lies between lo (inside) and hi (outside).
template <typename F>
Bracket bracket_surface(const F& f, double guess) {
  Bracket b{guess, f(guess), guess, 0.0};
  b.fhi = b.flo;
  double step = std::max(std::abs(b.flo), 1e-4);
  while (b.flo > 0.0) {
    FM_ASSERT(b.lo > 0.0, "simple_head: ray origin outside the head");
    b.hi = b.lo;
    b.fhi = b.flo;
    b.lo = std::max(0.0, b.lo - step);
    b.flo = f(b.lo);
    step *= 2.0;
  }
  while (b.fhi < 0.0) {
    FM_ASSERT(b.hi < 1.0, "simple_head: ray does not leave the head");
    b.lo = b.hi;
    b.flo = b.fhi;
    b.hi += step;
    b.fhi = f(b.hi);
    step *= 2.0;
  }
  return b;
}

// Distance along the ray from kRayOrigin to the surface: Illinois regula falsi inside the
// bracket (superlinear, never leaves it), to about 1e-12 m.
double hit_radius(const HeadField& field, Detail d, P3 dir, double guess) {
  const auto f = [&](double r) { return field(kRayOrigin + r * dir, d); };
  Bracket b = bracket_surface(f, guess);
  int side = 0;
  for (int it = 0; it < 100 && b.hi - b.lo > 1e-12; ++it) {
    const double r = b.hi - b.fhi * (b.hi - b.lo) / (b.fhi - b.flo);
    const double fr = f(r);
    if (std::abs(fr) < 1e-13) return r;
    if (fr > 0.0) {
      b.hi = r;
      b.fhi = fr;
      if (side == 1) b.flo *= 0.5;  // the same end moved twice: halve the other's weight
      side = 1;
    } else {
      b.lo = r;
      b.flo = fr;
      if (side == -1) b.fhi *= 0.5;
      side = -1;
    }
  }
  return 0.5 * (b.lo + b.hi);
}

struct Surface {
  HeadField field;
  Detail detail;
  // Surface point in direction (alpha, phi); `guess` carries the radius to the next call.
  P3 point(double alpha, double phi, double& guess) const {
    const P3 dir = ray_direction(alpha, phi);
    guess = hit_radius(field, detail, dir, guess);
    return kRayOrigin + guess * dir;
  }
};

// Linear inverse of a monotone table: the parameter where `cumulative` reaches `target`.
double invert_table(std::span<const double> cumulative, std::span<const double> param, double target) {
  const auto it = std::upper_bound(cumulative.begin(), cumulative.end(), target);
  const std::size_t i = std::clamp<std::size_t>(static_cast<std::size_t>(it - cumulative.begin()), 1,
                                                cumulative.size() - 1);
  const double span = cumulative[i] - cumulative[i - 1];
  const double t = span > 0.0 ? std::clamp((target - cumulative[i - 1]) / span, 0.0, 1.0) : 0.0;
  return param[i - 1] + t * (param[i] - param[i - 1]);
}

// Ray angle at which the surface meets the cut plane y = kNeckCutY (bisection: below the skull
// the hit height falls monotonically with alpha).
double cut_alpha(const Surface& s, double phi) {
  double lo = 0.5 * kPi, hi = kPi, guess = 0.1;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (s.point(mid, phi, guess).y > kNeckCutY) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

constexpr int kMeridians = 128;        // azimuths of the ring-placement tables
constexpr int kMeridianSamples = 384;  // samples along each meridian
constexpr int kRingSamples = 384;      // samples along each ring
// The measurements live between the forehead and the throat: rings are finest there (front
// midline heights), kCoarseSpacing times sparser on the crown and the lower neck.
constexpr double kFaceTopY = 0.085, kFaceBottomY = -0.13, kCoarseSpacing = 2.0;

// One meridian of the smooth surface sampled from the crown (alpha = 0) to the neck cut.
struct MeridianTable {
  std::vector<double> alpha, length, y;  // length: cumulative arc length from the crown
};

MeridianTable meridian_table(const Surface& base, double phi) {
  const std::size_t n = kMeridianSamples + 1;
  MeridianTable t{std::vector<double>(n), std::vector<double>(n), std::vector<double>(n)};
  const double end = cut_alpha(base, phi);
  double guess = 0.1;
  P3 prev;
  for (std::size_t q = 0; q < n; ++q) {
    t.alpha[q] = end * static_cast<double>(q) / kMeridianSamples;
    const P3 p = base.point(t.alpha[q], phi, guess);
    t.length[q] = q == 0 ? 0.0 : t.length[q - 1] + norm(p - prev);
    t.y[q] = p.y;
    prev = p;
  }
  return t;
}

double ring_spacing_at_height(double y_front) {
  const double coarse = std::max(smoothstep(kFaceTopY, kFaceTopY + 0.03, y_front),
                                 smoothstep(kFaceBottomY, kFaceBottomY - 0.03, y_front));
  return 1.0 + (kCoarseSpacing - 1.0) * coarse;
}

// A ring: u = fraction of meridian arc length from the crown, and its relative spacing.
struct RingLevel {
  double u, spacing;
};

// Ring levels in equal steps of spacing-weighted arc length along the front midline.
std::vector<RingLevel> ring_levels(const MeridianTable& front, int rings) {
  std::vector<double> weighted(front.length.size(), 0.0);
  for (std::size_t q = 1; q < weighted.size(); ++q) {
    const double ds = front.length[q] - front.length[q - 1];
    weighted[q] = weighted[q - 1] + ds / ring_spacing_at_height(0.5 * (front.y[q] + front.y[q - 1]));
  }
  std::vector<RingLevel> levels;
  for (int k = 0; k <= rings; ++k) {
    const double w = weighted.back() * k / rings;
    const double s = invert_table(weighted, front.length, w);
    levels.push_back({s / front.length.back(), ring_spacing_at_height(invert_table(weighted, front.y, w))});
  }
  return levels;
}

using RingAlphas = std::array<double, kMeridians>;  // alpha of one ring on every meridian

std::vector<RingAlphas> ring_alphas(std::span<const MeridianTable> meridians, std::span<const RingLevel> levels) {
  std::vector<RingAlphas> alphas(levels.size());
  for (std::size_t m = 0; m < meridians.size(); ++m) {
    const MeridianTable& t = meridians[m];
    for (std::size_t k = 0; k < levels.size(); ++k) {
      alphas[k][m] = invert_table(t.length, t.alpha, levels[k].u * t.length.back());
    }
  }
  return alphas;
}

double alpha_at(const RingAlphas& ring, double phi) {
  const double x = phi / (2.0 * kPi) * kMeridians;
  const double fl = std::floor(x);
  const int m0 = static_cast<int>(fl) % kMeridians;
  const double t = x - fl;
  const auto at = [&](int m) { return ring[static_cast<std::size_t>((m + kMeridians) % kMeridians)]; };
  return (1.0 - t) * at(m0) + t * at(m0 + 1);
}

// Relative target spacing along a ring: 1 on the face, kBackAzimuthWeight on the back, so
// the vertex budget goes where the measurements are.
double azimuth_spacing(double phi) {
  const double from_front = std::abs(std::remainder(phi, 2.0 * kPi));
  const double t = smoothstep(60.0 * kPi / 180.0, 120.0 * kPi / 180.0, from_front);
  return kFrontAzimuthWeight + (kBackAzimuthWeight - kFrontAzimuthWeight) * t;
}

// One ring sampled at kRingSamples + 1 azimuths (the last closes the loop) with the cumulative
// spacing-weighted arc length, used to place the ring's vertices.
struct RingTable {
  std::vector<double> phi, weighted_length;
};

RingTable ring_table(const Surface& full, const RingAlphas& alphas, double ring_spacing) {
  RingTable t{std::vector<double>(kRingSamples + 1), std::vector<double>(kRingSamples + 1)};
  double guess = 0.1;
  P3 prev;
  for (std::size_t q = 0; q < t.phi.size(); ++q) {
    t.phi[q] = 2.0 * kPi * static_cast<double>(q) / kRingSamples;
    const P3 p = full.point(alpha_at(alphas, t.phi[q]), t.phi[q], guess);
    const double spacing = std::max(ring_spacing, azimuth_spacing(t.phi[q] - kPi / kRingSamples));
    t.weighted_length[q] = q == 0 ? 0.0 : t.weighted_length[q - 1] + norm(p - prev) / spacing;
    prev = p;
  }
  return t;
}

// Joins ring a (nearer the crown) to ring b, both starting at the front midline, always taking
// the shorter diagonal. Faces (a_i, b_j, b_j+1) and (a_i, b_j, a_i+1) face outwards because
// "down" x "towards +phi" is the outward normal in these coordinates.
void stitch_rings(TriMesh& mesh, std::span<const VertexId> a, std::span<const VertexId> b) {
  const std::size_t m = a.size(), n = b.size();
  const auto d2 = [&](VertexId u, VertexId v) { return (mesh.vertices[ix(u)] - mesh.vertices[ix(v)]).squaredNorm(); };
  std::size_t ia = m == 1 ? 1 : 0, ib = 0;  // a one-vertex ring (the crown) never advances
  while (ia < m || ib < n) {
    const VertexId ca = a[ia % m], na = a[(ia + 1) % m], cb = b[ib % n], nb = b[(ib + 1) % n];
    if (ia == m || (ib < n && d2(ca, nb) < d2(na, cb))) {
      mesh.faces.push_back({ca, cb, nb});
      ++ib;
    } else {
      mesh.faces.push_back({ca, cb, na});
      ++ia;
    }
  }
}

// Vertices of one ring, equally spaced in weighted arc length from phi = 0 (the front midline).
std::vector<VertexId> add_ring_vertices(TriMesh& mesh, const Surface& full, const RingAlphas& alphas,
                                        const RingTable& table, int count) {
  std::vector<VertexId> ring;
  double guess = 0.1;
  for (int j = 0; j < count; ++j) {
    const double target = table.weighted_length.back() * j / count;
    const double phi = invert_table(table.weighted_length, table.phi, target);
    mesh.vertices.push_back(to_vec(full.point(alpha_at(alphas, phi), phi, guess)));
    ring.push_back(static_cast<VertexId>(mesh.vertices.size() - 1));
  }
  return ring;
}

TriMesh build_mesh(const HeadField& field, const SimpleHeadParams& p) {
  const Surface base{field, Detail::kBase}, full{field, Detail::kFull};
  std::vector<MeridianTable> meridians;
  for (int m = 0; m < kMeridians; ++m) meridians.push_back(meridian_table(base, 2.0 * kPi * m / kMeridians));
  const std::vector<RingLevel> levels = ring_levels(meridians[0], p.rings);
  const std::vector<RingAlphas> alphas = ring_alphas(meridians, levels);
  std::vector<RingTable> tables;
  double longest = 0.0;
  for (std::size_t k = 1; k < alphas.size(); ++k) {
    tables.push_back(ring_table(full, alphas[k], levels[k].spacing));
    longest = std::max(longest, tables.back().weighted_length.back());
  }
  const double spacing = longest / p.segments;
  TriMesh mesh;
  double guess = 0.1;
  mesh.vertices.push_back(to_vec(full.point(0.0, 0.0, guess)));  // the crown
  std::vector<VertexId> upper = {0};
  for (std::size_t k = 1; k < alphas.size(); ++k) {
    const RingTable& t = tables[k - 1];
    const int count = std::max(3, static_cast<int>(std::lround(t.weighted_length.back() / spacing)));
    std::vector<VertexId> ring = add_ring_vertices(mesh, full, alphas[k], t, count);
    stitch_rings(mesh, upper, ring);
    upper = std::move(ring);
  }
  return mesh;
}

// ---- Landmarks ----

// Depth z where the vertical line through (x, y) meets triangle (a, b, c), if it does: 2D
// barycentric weights in the xy plane, inclusive edges so that a line along a shared edge still
// hits. A cheap bounding-box test first, because this runs over every face.
bool depth_at(const Vec3& a, const Vec3& b, const Vec3& c, double x, double y, double& z) {
  if (x < std::min({a.x(), b.x(), c.x()}) || x > std::max({a.x(), b.x(), c.x()}) ||
      y < std::min({a.y(), b.y(), c.y()}) || y > std::max({a.y(), b.y(), c.y()})) {
    return false;
  }
  const double det = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
  if (std::abs(det) < 1e-18) return false;  // seen edge-on
  const double u = ((x - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (y - a.y())) / det;
  const double v = ((b.x() - a.x()) * (y - a.y()) - (x - a.x()) * (b.y() - a.y())) / det;
  constexpr double kEps = 1e-9;
  if (u < -kEps || v < -kEps || u + v > 1.0 + kEps) return false;
  z = a.z() + u * (b.z() - a.z()) + v * (c.z() - a.z());
  return true;
}

// The frontmost point of the mesh on the line through (x, y) parallel to z.
Vec3 on_mesh_in_front(const TriMesh& mesh, double x, double y) {
  double best = -1e30;
  for (const Face& f : mesh.faces) {
    double z = 0.0;
    if (depth_at(mesh.vertices[ix(f[0])], mesh.vertices[ix(f[1])], mesh.vertices[ix(f[2])], x, y, z)) {
      best = std::max(best, z);
    }
  }
  FM_ASSERT(best > -1e30, "simple_head: landmark line misses the mesh");
  return {x, y, best};
}

// Ray angle on the front midline (phi = 0) of the most anterior surface point with alpha in
// [lo, hi]: a coarse scan, then golden-section refinement around the best sample.
double most_anterior_alpha(const Surface& full, double lo, double hi) {
  const auto z_at = [&](double alpha) {
    double guess = 0.1;
    return full.point(alpha, 0.0, guess).z;
  };
  constexpr int kScan = 200;  // fine enough not to miss the bump, coarse enough to be cheap
  const double step = (hi - lo) / kScan;
  double best = lo, best_z = z_at(lo);
  for (int i = 1; i <= kScan; ++i) {
    const double alpha = lo + step * i, z = z_at(alpha);
    if (z > best_z) {
      best = alpha;
      best_z = z;
    }
  }
  double a = std::max(lo, best - step), b = std::min(hi, best + step);
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;  // golden section: keeps the maximum bracketed
  for (int it = 0; it < 60; ++it) {
    const double c = b - g * (b - a), d = a + g * (b - a);
    if (z_at(c) > z_at(d)) {
      b = d;
    } else {
      a = c;
    }
  }
  return 0.5 * (a + b);
}

// Ray angle whose midline surface point is at height y (bisection; the height falls with alpha
// overall, which is all the search windows built from it need).
double midline_alpha_at_height(const Surface& full, double y) {
  double lo = 0.0, hi = kPi, guess = 0.1;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (full.point(mid, 0.0, guess).y > y) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

// Moves the front-midline vertex nearest to `tip` onto it (along the midline, by less than half
// a ring step), so that the most anterior point of the surface is a vertex and hence also the
// most anterior point of the mesh. Returns its position.
Vec3 make_vertex_at(TriMesh& mesh, const Vec3& tip) {
  std::size_t best = mesh.vertices.size();
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    const Vec3& q = mesh.vertices[v];
    // Vertices at phi = 0 have x = 0 exactly (sin 0 = 0).
    if (q.x() == 0.0 && q.z() > 0.0 && (best == mesh.vertices.size() || (q - tip).norm() < (mesh.vertices[best] - tip).norm())) {
      best = v;
    }
  }
  FM_ASSERT(best < mesh.vertices.size(), "simple_head: no midline vertex");
  mesh.vertices[best] = tip;
  return tip;
}

FaceLandmarks place_landmarks(TriMesh& mesh, const HeadField& field) {
  const Surface full{field, Detail::kFull};
  double guess = 0.1;
  const double a_nose = most_anterior_alpha(full, midline_alpha_at_height(full, kNoseTipY + 0.015),
                                            midline_alpha_at_height(full, kNoseTipY - 0.015));
  const double a_chin = most_anterior_alpha(full, midline_alpha_at_height(full, kChinY + 0.012),
                                            midline_alpha_at_height(full, kChinY - 0.012));
  FaceLandmarks lm;
  lm.nose_tip = make_vertex_at(mesh, to_vec(full.point(a_nose, 0.0, guess)));
  lm.left_eye = on_mesh_in_front(mesh, kEyeHalfSpan, kEyeY);
  lm.right_eye = on_mesh_in_front(mesh, -kEyeHalfSpan, kEyeY);
  lm.chin = on_mesh_in_front(mesh, 0.0, full.point(a_chin, 0.0, guess).y);
  return lm;
}

}  // namespace

SimpleHead make_simple_head(const SimpleHeadParams& p) {
  FM_ASSERT(p.scale > 0.0 && p.rings >= 16 && p.segments >= 16 && p.fat >= 0.0 && p.fat <= 1.0,
            "make_simple_head: parameter out of range");
  const HeadField field{p.fat};
  SimpleHead head{build_mesh(field, p), {}};
  head.landmarks = place_landmarks(head.mesh, field);
  for (Vec3& v : head.mesh.vertices) v *= p.scale;
  for (Vec3* l : {&head.landmarks.left_eye, &head.landmarks.right_eye, &head.landmarks.nose_tip, &head.landmarks.chin}) {
    *l *= p.scale;
  }
  return head;
}

}  // namespace fm::sim
