#include "sim/implicit_mesher.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <unordered_map>
#include <vector>

#include "algo/core/assert.h"

namespace fm::sim {
namespace {

// The six Kuhn tetrahedra of a cube around its diagonal 0 -> 7 (corner bits: x = 1, y = 2, z = 4).
constexpr std::array<std::array<int, 4>, 6> kTets{{{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7},
                                                   {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}}};

struct Lattice {
  Vec3 origin;
  double h;
  std::int64_t nx, ny, nz;  // nodes
  Vec3 node(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return origin + h * Vec3(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k));
  }
  std::int64_t index(std::int64_t i, std::int64_t j, std::int64_t k) const { return (k * ny + j) * nx + i; }
};

class Extractor {
 public:
  Extractor(const std::function<double(const Vec3&)>& f, const Lattice& l) : f_(f), l_(l) {}

  void block(std::int64_t bi, std::int64_t bj, std::int64_t bk) {
    constexpr std::int64_t B = kBlockCells, N = B + 1;
    const std::int64_t i0 = bi * B, j0 = bj * B, k0 = bk * B;
    const std::int64_t ci = std::min(B, l_.nx - 1 - i0), cj = std::min(B, l_.ny - 1 - j0), ck = std::min(B, l_.nz - 1 - k0);
    if (ci <= 0 || cj <= 0 || ck <= 0) return;
    values_.assign(static_cast<std::size_t>(N * N * N), 0.0);
    auto at = [&](std::int64_t a, std::int64_t b, std::int64_t c) -> double& {
      return values_[static_cast<std::size_t>((c * N + b) * N + a)];
    };
    for (std::int64_t c = 0; c <= ck; ++c) {
      for (std::int64_t b = 0; b <= cj; ++b) {
        for (std::int64_t a = 0; a <= ci; ++a) at(a, b, c) = f_(l_.node(i0 + a, j0 + b, k0 + c));
      }
    }
    for (std::int64_t c = 0; c < ck; ++c) {
      for (std::int64_t b = 0; b < cj; ++b) {
        for (std::int64_t a = 0; a < ci; ++a) {
          std::array<double, 8> v{};
          bool any_in = false, any_out = false;
          for (int q = 0; q < 8; ++q) {
            v[static_cast<std::size_t>(q)] = at(a + (q & 1), b + ((q >> 1) & 1), c + ((q >> 2) & 1));
            (v[static_cast<std::size_t>(q)] < 0.0 ? any_in : any_out) = true;
          }
          if (any_in && any_out) cube(i0 + a, j0 + b, k0 + c, v);
        }
      }
    }
  }

  TriMesh take() { return std::move(mesh_); }

 private:
  VertexId edge_vertex(std::int64_t i, std::int64_t j, std::int64_t k, int ca, int cb, double va, double vb) {
    // Kuhn edges join a corner to one whose bits contain it: key = lower corner + direction bits.
    if ((ca & cb) != ca) {
      std::swap(ca, cb);
      std::swap(va, vb);
    }
    const std::int64_t li = i + (ca & 1), lj = j + ((ca >> 1) & 1), lk = k + ((ca >> 2) & 1);
    const int dir = ca ^ cb;
    const auto key = static_cast<std::uint64_t>(l_.index(li, lj, lk)) * 8u + static_cast<std::uint64_t>(dir);
    const auto [it, inserted] = edges_.try_emplace(key, static_cast<VertexId>(mesh_.vertices.size()));
    if (inserted) {
      const Vec3 pa = l_.node(li, lj, lk);
      const Vec3 pb = l_.node(li + (dir & 1), lj + ((dir >> 1) & 1), lk + ((dir >> 2) & 1));
      const double t = std::clamp(va / (va - vb), 1e-3, 1.0 - 1e-3);
      mesh_.vertices.push_back(pa + t * (pb - pa));
    }
    return it->second;
  }

  void emit(VertexId a, VertexId b, VertexId c, const Vec3& outward) {
    const Vec3& pa = mesh_.vertices[ix(a)];
    const Vec3 n = (mesh_.vertices[ix(b)] - pa).cross(mesh_.vertices[ix(c)] - pa);
    if (n.dot(outward) >= 0.0) {
      mesh_.faces.push_back({a, b, c});
    } else {
      mesh_.faces.push_back({a, c, b});
    }
  }

  void cube(std::int64_t i, std::int64_t j, std::int64_t k, const std::array<double, 8>& v) {
    for (const auto& tet : kTets) {
      std::array<int, 4> in{}, out{};
      int n_in = 0, n_out = 0;
      for (int c : tet) (v[static_cast<std::size_t>(c)] < 0.0 ? in[static_cast<std::size_t>(n_in++)] : out[static_cast<std::size_t>(n_out++)]) = c;
      if (n_in == 0 || n_out == 0) continue;
      auto corner = [&](int c) { return l_.node(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1)); };
      Vec3 cin = Vec3::Zero(), cout = Vec3::Zero();
      for (int q = 0; q < n_in; ++q) cin += corner(in[static_cast<std::size_t>(q)]);
      for (int q = 0; q < n_out; ++q) cout += corner(out[static_cast<std::size_t>(q)]);
      const Vec3 outward = cout / n_out - cin / n_in;
      auto ev = [&](int a, int b) {
        return edge_vertex(i, j, k, a, b, v[static_cast<std::size_t>(a)], v[static_cast<std::size_t>(b)]);
      };
      if (n_in == 1 || n_out == 1) {
        const int apex = n_in == 1 ? in[0] : out[0];
        const std::array<int, 4>& others = n_in == 1 ? out : in;
        emit(ev(apex, others[0]), ev(apex, others[1]), ev(apex, others[2]), outward);
      } else {
        const VertexId a = ev(in[0], out[0]), b = ev(in[0], out[1]), c = ev(in[1], out[1]), d = ev(in[1], out[0]);
        emit(a, b, c, outward);
        emit(a, c, d, outward);
      }
    }
  }

  const std::function<double(const Vec3&)>& f_;
  const Lattice& l_;
  std::vector<double> values_;
  std::unordered_map<std::uint64_t, VertexId> edges_;  // looked up only, never iterated
  TriMesh mesh_;
};

// Keeps the connected component with the most faces; vertices renumbered in their old order.
void keep_largest_component(TriMesh& m) {
  std::vector<VertexId> parent(m.num_vertices());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](VertexId x) {
    while (parent[ix(x)] != x) {
      parent[ix(x)] = parent[ix(parent[ix(x)])];
      x = parent[ix(x)];
    }
    return x;
  };
  for (const Face& f : m.faces) {
    for (int e = 1; e < 3; ++e) {
      const VertexId a = find(f[0]), b = find(f[static_cast<std::size_t>(e)]);
      if (a != b) parent[ix(std::max(a, b))] = std::min(a, b);
    }
  }
  std::vector<std::int64_t> count(m.num_vertices(), 0);
  for (const Face& f : m.faces) ++count[ix(find(f[0]))];
  const auto best = static_cast<VertexId>(std::max_element(count.begin(), count.end()) - count.begin());
  std::vector<VertexId> remap(m.num_vertices(), -1);
  TriMesh out;
  for (const Face& f : m.faces) {
    if (find(f[0]) != best) continue;
    Face g{};
    for (std::size_t c = 0; c < 3; ++c) {
      VertexId& r = remap[ix(f[c])];
      if (r < 0) {
        r = static_cast<VertexId>(out.vertices.size());
        out.vertices.push_back(m.vertices[ix(f[c])]);
      }
      g[c] = r;
    }
    out.faces.push_back(g);
  }
  // Renumber in the old vertex order (first use order depends on the face order only, which is
  // deterministic; sorting keeps vertex order monotone with the lattice traversal).
  std::vector<std::pair<VertexId, VertexId>> order;  // (old, new)
  for (std::size_t v = 0; v < remap.size(); ++v) {
    if (remap[v] >= 0) order.emplace_back(static_cast<VertexId>(v), remap[v]);
  }
  std::vector<VertexId> final_id(out.vertices.size());
  std::vector<Vec3> verts(out.vertices.size());
  for (std::size_t q = 0; q < order.size(); ++q) {
    final_id[ix(order[q].second)] = static_cast<VertexId>(q);
    verts[q] = m.vertices[ix(order[q].first)];
  }
  for (Face& f : out.faces) {
    for (VertexId& v : f) v = final_id[ix(v)];
  }
  out.vertices = std::move(verts);
  m = std::move(out);
}

// Forward differences from a known value f(p) = v: three evaluations.
Vec3 gradient(const std::function<double(const Vec3&)>& f, const Vec3& p, double v, double e) {
  return Vec3(f(p + Vec3(e, 0.0, 0.0)) - v, f(p + Vec3(0.0, e, 0.0)) - v, f(p + Vec3(0.0, 0.0, e)) - v) / e;
}

// Newton steps onto f = 0 along a gradient refreshed every step, each at most max_step long;
// stops when |f| < tol.
Vec3 project(const std::function<double(const Vec3&)>& f, Vec3 p, int iterations, double e, double max_step, double tol) {
  for (int it = 0; it < iterations; ++it) {
    const double v = f(p);
    if (std::abs(v) < tol) break;
    const Vec3 g = gradient(f, p, v, e);
    const double g2 = g.squaredNorm();
    if (!(g2 > 1e-12)) break;
    Vec3 step = -v * g / g2;
    if (step.norm() > max_step) step *= max_step / step.norm();
    p += step;
  }
  return p;
}

}  // namespace

TriMesh mesh_implicit(const std::function<double(const Vec3&)>& f_space, const ImplicitMeshParams& p) {
  FM_ASSERT(p.cell_m > 0.0 && (p.box_max - p.box_min).minCoeff() > 0.0, "mesh_implicit: bad lattice");
  // The field over the lattice space (the identity map unless one is given).
  const std::function<double(const Vec3&)> f_lattice =
      p.lattice_to_space ? std::function<double(const Vec3&)>([&](const Vec3& u) { return f_space(p.lattice_to_space(u)); })
                         : f_space;
  const auto& f = f_lattice;
  const Vec3 size = p.box_max - p.box_min;
  Lattice l{p.box_min, p.cell_m, static_cast<std::int64_t>(std::ceil(size.x() / p.cell_m)) + 1,
            static_cast<std::int64_t>(std::ceil(size.y() / p.cell_m)) + 1,
            static_cast<std::int64_t>(std::ceil(size.z() / p.cell_m)) + 1};
  Extractor ex(f, l);
  const std::int64_t bx = (l.nx - 1 + kBlockCells - 1) / kBlockCells, by = (l.ny - 1 + kBlockCells - 1) / kBlockCells,
                     bz = (l.nz - 1 + kBlockCells - 1) / kBlockCells;
  // A block is visited when the surface can reach it: |f(centre)| below band_factor times the
  // block's radius in space (the farthest mapped corner from the mapped centre).
  for (std::int64_t k = 0; k < bz; ++k) {
    for (std::int64_t j = 0; j < by; ++j) {
      for (std::int64_t i = 0; i < bx; ++i) {
        const Vec3 u0 = l.node(i * kBlockCells, j * kBlockCells, k * kBlockCells);
        const Vec3 centre = u0 + Vec3::Constant(0.5 * kBlockCells * p.cell_m);
        const Vec3 c = p.lattice_to_space ? p.lattice_to_space(centre) : centre;
        double radius = 0.0;
        for (int q = 0; q < 8; ++q) {
          const Vec3 corner = u0 + kBlockCells * p.cell_m * Vec3(q & 1, (q >> 1) & 1, (q >> 2) & 1);
          radius = std::max(radius, ((p.lattice_to_space ? p.lattice_to_space(corner) : corner) - c).norm());
        }
        if (std::abs(f_space(c)) < p.band_factor * radius) ex.block(i, j, k);
      }
    }
  }
  TriMesh mesh = ex.take();
  if (mesh.faces.empty()) return mesh;
  keep_largest_component(mesh);
  if (p.lattice_to_space) {
    for (Vec3& v : mesh.vertices) v = p.lattice_to_space(v);
  }
  const auto& fs = f_space;
  const double e = 1e-3 * p.cell_m, max_step = 0.5 * p.cell_m, tol = 1e-6 * p.cell_m;
  auto still = [&](const Vec3& x) { return p.keep_still && p.keep_still(x); };
  for (Vec3& v : mesh.vertices) {
    if (!still(v)) v = project(fs, v, p.project_iterations, e, max_step, tol);
  }
  if (p.relax_iterations > 0) {
    std::vector<std::vector<VertexId>> nb(mesh.num_vertices());
    for (const Face& t : mesh.faces) {
      for (std::size_t c = 0; c < 3; ++c) {
        nb[ix(t[c])].push_back(t[(c + 1) % 3]);
        nb[ix(t[c])].push_back(t[(c + 2) % 3]);
      }
    }
    for (auto& n : nb) {
      std::sort(n.begin(), n.end());
      n.erase(std::unique(n.begin(), n.end()), n.end());
    }
    std::vector<Vec3> next(mesh.num_vertices());
    for (std::int32_t it = 0; it < p.relax_iterations; ++it) {
      for (std::size_t v = 0; v < mesh.num_vertices(); ++v) {
        const Vec3& x = mesh.vertices[v];
        next[v] = x;
        if (nb[v].empty() || still(x)) continue;
        Vec3 c = Vec3::Zero();
        for (VertexId u : nb[v]) c += mesh.vertices[ix(u)];
        c /= static_cast<double>(nb[v].size());
        Vec3 n = gradient(fs, x, fs(x), e);
        if (n.norm() > 0.0) n.normalize();
        Vec3 d = c - x;
        d -= d.dot(n) * n;
        next[v] = project(fs, x + 0.5 * d, 3, e, max_step, tol);
      }
      mesh.vertices.swap(next);
    }
  }
  return mesh;
}

}  // namespace fm::sim
