#include "algo/surface/poisson_reconstructor.h"

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

#include <algorithm>
#include <cmath>
#include <numbers>

#include "algo/core/assert.h"

namespace fm {
namespace {

constexpr std::size_t kMinPoints = 16;

std::array<std::size_t, 8> corner_offsets(std::int32_t nx, std::int32_t ny) {
  std::array<std::size_t, 8> off{};
  for (std::size_t m = 0; m < 8; ++m) off[m] = (m & 1) + ((m >> 1) & 1) * ix(nx) + ((m >> 2) & 1) * ix(nx) * ix(ny);
  return off;
}

std::array<float, 8> corner_weights(const Eigen::Vector3f& f) {
  std::array<float, 8> w{};
  for (std::size_t m = 0; m < 8; ++m) {
    w[m] = ((m & 1) != 0 ? f.x() : 1.0f - f.x()) * ((m & 2) != 0 ? f.y() : 1.0f - f.y()) *
           ((m & 4) != 0 ? f.z() : 1.0f - f.z());
  }
  return w;
}

// Four interleaved double partial sums (fixed order, so deterministic) let the loop pipeline.
double dot(const std::vector<float>& a, const std::vector<float>& b, std::size_t n) {
  std::array<double, 4> s{};
  std::size_t i = 0;
  for (; i + 4 <= n; i += 4) {
    for (std::size_t j = 0; j < 4; ++j) s[j] += static_cast<double>(a[i + j]) * static_cast<double>(b[i + j]);
  }
  for (; i < n; ++i) s[0] += static_cast<double>(a[i]) * static_cast<double>(b[i]);
  return (s[0] + s[1]) + (s[2] + s[3]);
}

bool finite(const Vec3& v) { return v.allFinite(); }

}  // namespace

// x += alpha p; r -= alpha q; q := z = M^-1 r; returns r.z and sets *rr = r.r, in one pass
// (the solver is memory-bound), with fixed-order partial sums.
double PoissonReconstructor::cg_update(float alpha, Level& lv, double* rr) {
  const std::size_t n = lv.nodes();
  float* x = lv.x.data();
  float* r = lv.r.data();
  float* q = lv.q.data();
  const float* p = lv.p.data();
  const float* m = lv.diag.data();
  std::array<double, 4> rz{}, r2{};
  for (std::size_t i = 0; i < n; ++i) {
    x[i] += alpha * p[i];
    r[i] -= alpha * q[i];
    q[i] = m[i] * r[i];
    const auto ri = static_cast<double>(r[i]);
    rz[i & 3] += ri * static_cast<double>(q[i]);
    r2[i & 3] += ri * ri;
  }
  *rr = (r2[0] + r2[1]) + (r2[2] + r2[3]);
  return (rz[0] + rz[1]) + (rz[2] + rz[3]);
}

namespace {

}  // namespace

PoissonReconstructor::PoissonReconstructor(const PoissonConfig& config) : cfg_(config) {
  FM_ASSERT(cfg_.levels >= 1 && cfg_.levels <= 6, "PoissonConfig: levels must be 1..6");
  const std::int32_t m = 1 << (cfg_.levels - 1);
  FM_ASSERT(cfg_.max_resolution % m == 0 && cfg_.max_resolution / m >= 4,
            "PoissonConfig: max_resolution must be a multiple of 2^(levels-1), coarsest >= 4 cells");
  FM_ASSERT(cfg_.padding >= 0.0 && cfg_.cell_m >= 0.0 && cfg_.screening_weight >= 0.0 && cfg_.cg_iterations >= 1 &&
                cfg_.cg_tolerance > 0.0 && cfg_.density_radius_cells > 0.0,
            "PoissonConfig: out of range");
  levels_.resize(ix(cfg_.levels));
  for (std::size_t l = 0; l < levels_.size(); ++l) {
    const std::size_t n = ix(cfg_.max_resolution >> l) + 1;
    const std::size_t nodes = n * n * n;
    // Capacity for the worst case, reserved, not filled: untouched pages cost no memory
    // (RSS), so a face grid (about a third of the cube) makes resident only what it uses.
    for (auto* v : {&levels_[l].x, &levels_[l].r, &levels_[l].p, &levels_[l].q, &levels_[l].diag}) {
      v->reserve(nodes);
    }
  }
  for (auto* v : {&pos_, &nrm_}) v->reserve(cfg_.max_points);
  for (auto* v : {&conf_, &area_}) v->reserve(cfg_.max_points);
  base_.reserve(cfg_.max_points);
  frac_.reserve(cfg_.max_points);
  screen_.reserve(cfg_.max_points);
}

Status PoissonReconstructor::prepare_points(std::span<const Vec3> points, std::span<const Vec3> normals,
                                            std::span<const double> weights) {
  if (points.size() != normals.size() || (!weights.empty() && weights.size() != points.size())) {
    return make_error(ErrorCode::kInvalidArgument, "poisson: points, normals and weights differ in size");
  }
  pos_.clear(), nrm_.clear(), conf_.clear(), area_.clear();
  double conf_sum = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    if (!finite(points[i]) || !finite(normals[i]) || !std::isfinite(w) || w < 0.0) {
      return make_error(ErrorCode::kInvalidArgument, "poisson: non-finite point, normal or weight");
    }
    const double len = normals[i].norm();
    if (len < 1e-12 || w == 0.0) continue;
    pos_.push_back(points[i]);
    nrm_.push_back(normals[i] / len);
    conf_.push_back(w);
    conf_sum += w;
  }
  if (pos_.size() < kMinPoints) return make_error(ErrorCode::kInvalidArgument, "poisson: fewer than 16 usable points");
  const double mean = conf_sum / static_cast<double>(pos_.size());
  for (double& c : conf_) c /= mean;
  return {};
}

void PoissonReconstructor::setup_grid() {
  Vec3 lo = pos_[0], hi = pos_[0];
  for (const Vec3& p : pos_) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const Vec3 ext = hi - lo;
  const double pad = cfg_.padding * ext.maxCoeff();
  const double side = ext.maxCoeff() + 2.0 * pad;
  const double h = std::max(std::max(side, 1e-6) / cfg_.max_resolution, cfg_.cell_m);
  const std::int32_t m = 1 << (cfg_.levels - 1);
  std::array<std::int32_t, 3> cells{};
  for (int a = 0; a < 3; ++a) {
    const auto need = static_cast<std::int32_t>(std::ceil((ext[a] + 2.0 * pad) / h / m - 1e-9)) * m;
    cells[static_cast<std::size_t>(a)] = std::clamp(need, 2 * m, cfg_.max_resolution);
  }
  const Vec3 centre = 0.5 * (lo + hi);
  origin_ = centre - 0.5 * h * Vec3(cells[0], cells[1], cells[2]);
  for (std::size_t l = 0; l < levels_.size(); ++l) {
    levels_[l].nx = (cells[0] >> l) + 1;
    levels_[l].ny = (cells[1] >> l) + 1;
    levels_[l].nz = (cells[2] >> l) + 1;
    levels_[l].h = h * static_cast<double>(1 << l);
    Level& lv = levels_[l];
    for (auto* v : {&lv.x, &lv.r, &lv.p, &lv.q, &lv.diag}) v->resize(lv.nodes());  // within the capacity
  }
}

void PoissonReconstructor::bind_points(const Level& lv) {
  const std::size_t n = pos_.size();
  base_.resize(n), frac_.resize(n), screen_.resize(n);
  const double h_fine = levels_[0].h;
  const std::array<std::int32_t, 3> dims{lv.nx, lv.ny, lv.nz};
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3 g = (pos_[k] - origin_) / lv.h;
    std::array<std::int32_t, 3> b{};
    for (std::size_t a = 0; a < 3; ++a) {
      b[a] = std::clamp(static_cast<std::int32_t>(std::floor(g[static_cast<Eigen::Index>(a)])), 0, dims[a] - 2);
      frac_[k][static_cast<Eigen::Index>(a)] =
          static_cast<float>(std::clamp(g[static_cast<Eigen::Index>(a)] - b[a], 0.0, 1.0));
    }
    base_[k] = (b[2] * lv.ny + b[1]) * lv.nx + b[0];
    screen_[k] = static_cast<float>(cfg_.screening_weight * conf_[k] * area_[k] / (h_fine * lv.h));
  }
}

// Into lv.r (the solver starts from r = b and subtracts A x0 in place: no array for b).
void PoissonReconstructor::build_rhs(Level& lv) {
  const std::size_t nodes = lv.nodes();
  std::vector<float>& b = lv.r;
  std::fill_n(b.begin(), nodes, 0.0f);
  const auto off = corner_offsets(lv.nx, lv.ny);
  const std::array<std::size_t, 3> stride{1, ix(lv.nx), ix(lv.nx) * ix(lv.ny)};
  const std::array<std::int32_t, 3> dims{lv.nx, lv.ny, lv.nz};
  const double inv_h3 = 1.0 / (lv.h * lv.h * lv.h);
  for (std::size_t d = 0; d < 3; ++d) {
    std::vector<float>& v = lv.q;  // scratch: component d of V at the nodes
    std::fill_n(v.begin(), nodes, 0.0f);
    for (std::size_t k = 0; k < pos_.size(); ++k) {
      const auto w = corner_weights(frac_[k]);
      const auto s = static_cast<float>(conf_[k] * area_[k] * nrm_[k][static_cast<Eigen::Index>(d)] * inv_h3);
      for (std::size_t m = 0; m < 8; ++m) v[ix(base_[k]) + off[m]] += s * w[m];
    }
    const auto half_h = static_cast<float>(0.5 * lv.h);
    for (std::int32_t z = 0; z < lv.nz; ++z) {
      for (std::int32_t y = 0; y < lv.ny; ++y) {
        for (std::int32_t x = 0; x < lv.nx; ++x) {
          const std::array<std::int32_t, 3> c{x, y, z};
          if (c[d] + 1 >= dims[d]) continue;
          const std::size_t i = (ix(z) * ix(lv.ny) + ix(y)) * ix(lv.nx) + ix(x), j = i + stride[d];
          const float ve = half_h * (v[i] + v[j]);  // h * V on the edge
          b[i] -= ve;
          b[j] += ve;
        }
      }
    }
  }
}

void PoissonReconstructor::build_diagonal(Level& lv) {
  for (std::int32_t z = 0; z < lv.nz; ++z) {
    for (std::int32_t y = 0; y < lv.ny; ++y) {
      for (std::int32_t x = 0; x < lv.nx; ++x) {
        const int deg = (x > 0) + (x + 1 < lv.nx) + (y > 0) + (y + 1 < lv.ny) + (z > 0) + (z + 1 < lv.nz);
        lv.diag[(ix(z) * ix(lv.ny) + ix(y)) * ix(lv.nx) + ix(x)] = static_cast<float>(deg);
      }
    }
  }
  const auto off = corner_offsets(lv.nx, lv.ny);
  for (std::size_t k = 0; k < pos_.size(); ++k) {
    const auto w = corner_weights(frac_[k]);
    for (std::size_t m = 0; m < 8; ++m) lv.diag[ix(base_[k]) + off[m]] += screen_[k] * w[m] * w[m];
  }
  for (std::size_t i = 0; i < lv.nodes(); ++i) lv.diag[i] = 1.0f / lv.diag[i];  // stored inverted
}

void PoissonReconstructor::apply(const Level& lv, const std::vector<float>& in, std::vector<float>& out) const {
  const std::size_t sy = ix(lv.nx), sz = ix(lv.nx) * ix(lv.ny);
  const float* u = in.data();
  float* o = out.data();
  for (std::int32_t z = 0; z < lv.nz; ++z) {
    for (std::int32_t y = 0; y < lv.ny; ++y) {
      const std::size_t row = ix(z) * sz + ix(y) * sy;
      const auto node = [&](std::int32_t x) {
        const std::size_t i = row + ix(x);
        const float c = u[i];
        float acc = 0.0f;
        if (x > 0) acc += c - u[i - 1];
        if (x + 1 < lv.nx) acc += c - u[i + 1];
        if (y > 0) acc += c - u[i - sy];
        if (y + 1 < lv.ny) acc += c - u[i + sy];
        if (z > 0) acc += c - u[i - sz];
        if (z + 1 < lv.nz) acc += c - u[i + sz];
        o[i] = acc;
      };
      const bool interior_row = y > 0 && y + 1 < lv.ny && z > 0 && z + 1 < lv.nz;
      if (!interior_row) {
        for (std::int32_t x = 0; x < lv.nx; ++x) node(x);
        continue;
      }
      node(0);
      for (std::size_t i = row + 1; i + 1 < row + sy; ++i) {  // branch-free 7-point stencil
        o[i] = 6.0f * u[i] - ((u[i - 1] + u[i + 1]) + (u[i - sy] + u[i + sy]) + (u[i - sz] + u[i + sz]));
      }
      node(lv.nx - 1);
    }
  }
  const auto off = corner_offsets(lv.nx, lv.ny);
  for (std::size_t k = 0; k < pos_.size(); ++k) {
    const auto w = corner_weights(frac_[k]);
    const std::size_t b = ix(base_[k]);
    float v = 0.0f;
    for (std::size_t m = 0; m < 8; ++m) v += w[m] * in[b + off[m]];
    v *= screen_[k];
    for (std::size_t m = 0; m < 8; ++m) out[b + off[m]] += w[m] * v;
  }
}

std::int32_t PoissonReconstructor::solve(Level& lv, double* relative_residual) {
  const std::size_t n = lv.nodes();
  const double b_norm = std::sqrt(dot(lv.r, lv.r, n));  // r holds b (build_rhs)
  *relative_residual = 0.0;
  if (b_norm == 0.0) return 0;
  apply(lv, lv.x, lv.q);
  for (std::size_t i = 0; i < n; ++i) lv.r[i] = lv.r[i] - lv.q[i];
  for (std::size_t i = 0; i < n; ++i) lv.p[i] = lv.diag[i] * lv.r[i];
  double rz = dot(lv.r, lv.p, n);
  double rr = dot(lv.r, lv.r, n);
  std::int32_t it = 0;
  for (; it < cfg_.cg_iterations; ++it) {
    *relative_residual = std::sqrt(rr) / b_norm;
    if (*relative_residual <= cfg_.cg_tolerance) break;
    apply(lv, lv.p, lv.q);
    const double pq = dot(lv.p, lv.q, n);
    if (!(pq > 0.0)) break;
    const auto alpha = static_cast<float>(rz / pq);
    const double rz_new = cg_update(alpha, lv, &rr);
    const auto beta = static_cast<float>(rz_new / rz);
    rz = rz_new;
    float* p = lv.p.data();
    const float* z = lv.q.data();
    for (std::size_t i = 0; i < n; ++i) p[i] = z[i] + beta * p[i];
  }
  if (it == cfg_.cg_iterations) *relative_residual = std::sqrt(rr) / b_norm;
  return it;
}

void PoissonReconstructor::prolong(const Level& coarse, Level& fine) const {
  const auto at = [&](std::int32_t x, std::int32_t y, std::int32_t z) {
    return coarse.x[(ix(z) * ix(coarse.ny) + ix(y)) * ix(coarse.nx) + ix(x)];
  };
  for (std::int32_t z = 0; z < fine.nz; ++z) {
    for (std::int32_t y = 0; y < fine.ny; ++y) {
      for (std::int32_t x = 0; x < fine.nx; ++x) {
        const std::int32_t x0 = x / 2, y0 = y / 2, z0 = z / 2;
        const std::int32_t x1 = x0 + (x & 1), y1 = y0 + (y & 1), z1 = z0 + (z & 1);
        const float v = at(x0, y0, z0) + at(x1, y0, z0) + at(x0, y1, z0) + at(x1, y1, z0) + at(x0, y0, z1) +
                        at(x1, y0, z1) + at(x0, y1, z1) + at(x1, y1, z1);
        fine.x[(ix(z) * ix(fine.ny) + ix(y)) * ix(fine.nx) + ix(x)] = 0.125f * v;
      }
    }
  }
}

float PoissonReconstructor::mean_at_samples(const Level& lv) const {
  const auto off = corner_offsets(lv.nx, lv.ny);
  double sum = 0.0, wsum = 0.0;
  for (std::size_t k = 0; k < pos_.size(); ++k) {
    const auto w = corner_weights(frac_[k]);
    double v = 0.0;
    for (std::size_t m = 0; m < 8; ++m) v += static_cast<double>(w[m] * lv.x[ix(base_[k]) + off[m]]);
    sum += conf_[k] * v;
    wsum += conf_[k];
  }
  return static_cast<float>(sum / wsum);
}

Result<PoissonStats> PoissonReconstructor::reconstruct(std::span<const Vec3> points, std::span<const Vec3> normals,
                                                       std::span<const double> weights, TriMesh& out) {
  if (Status s = prepare_points(points, normals, weights); !s.ok()) return std::move(s).error();
  setup_grid();
  const double radius = cfg_.density_radius_cells * levels_[0].h;
  density_grid_.build(pos_, radius);
  area_.resize(pos_.size());
  const double disk = std::numbers::pi * radius * radius;
  for (std::size_t k = 0; k < pos_.size(); ++k) area_[k] = disk / density_grid_.count_within(pos_[k], radius);

  PoissonStats stats;
  for (std::size_t l = levels_.size(); l-- > 0;) {
    Level& lv = levels_[l];
    bind_points(lv);
    build_rhs(lv);
    build_diagonal(lv);
    if (l + 1 == levels_.size()) {
      std::fill_n(lv.x.begin(), lv.nodes(), 0.0f);
    } else {
      prolong(levels_[l + 1], lv);
    }
    double residual = 0.0;
    stats.cg_iterations[l] = solve(lv, &residual);
    if (l == 0) stats.relative_residual = residual;
  }
  iso_ = mean_at_samples(levels_[0]);
  extractor_.extract(implicit_function(), iso_, out);
  const Level& f = levels_[0];
  stats.nx = f.nx, stats.ny = f.ny, stats.nz = f.nz;
  stats.cell_m = f.h;
  stats.origin = origin_;
  stats.iso = iso_;
  return stats;
}

void PoissonReconstructor::release_grids() noexcept {
#if defined(__linux__)
  const auto page = static_cast<std::uintptr_t>(::sysconf(_SC_PAGESIZE));
  for (Level& lv : levels_) {
    for (auto* v : {&lv.x, &lv.r, &lv.p, &lv.q, &lv.diag}) {
      // Whole pages inside the vector's storage only (the allocator's bookkeeping around it stays).
      const auto begin = reinterpret_cast<std::uintptr_t>(v->data());
      const std::uintptr_t end = begin + v->capacity() * sizeof(float);
      const std::uintptr_t first = (begin + page - 1) / page * page, last = end / page * page;
      if (last > first) (void)::madvise(reinterpret_cast<void*>(first), last - first, MADV_DONTNEED);
    }
  }
#endif
}

ScalarGridView PoissonReconstructor::implicit_function() const {
  const Level& f = levels_[0];
  return ScalarGridView{f.x.data(), f.nx, f.ny, f.nz, origin_, f.h};
}

}  // namespace fm
