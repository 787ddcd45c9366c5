#include "algo/surface/marching_tetrahedra.h"

#include <algorithm>
#include <array>

#include "algo/core/assert.h"

namespace fm {
namespace {

// The six Kuhn tetrahedra: corner masks (bit 0 = +x, bit 1 = +y, bit 2 = +z) along monotone paths.
constexpr std::array<std::array<int, 4>, 6> kTets = {{
    {0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}}};

constexpr double kMinT = 1e-4;

struct Cube {
  std::array<float, 8> value;
  std::array<Vec3, 8> pos;
  std::int32_t x, y;
};

class Extractor {
 public:
  Extractor(const ScalarGridView& g, float iso, std::vector<std::int32_t>& lo, std::vector<std::int32_t>& hi,
            TriMesh& out)
      : g_(g), iso_(iso), lo_(lo), hi_(hi), out_(out) {}

  void run() {
    const std::size_t slab = ix(g_.nx) * ix(g_.ny) * 7;
    lo_.assign(slab, -1);
    hi_.assign(slab, -1);
    lo_first_ = hi_first_ = 0;
    for (std::int32_t z = 0; z + 1 < g_.nz; ++z) {
      for (std::int32_t y = 0; y + 1 < g_.ny; ++y) {
        for (std::int32_t x = 0; x + 1 < g_.nx; ++x) march_cube(x, y, z);
      }
      // Instead of clearing the recycled map, ignore ids made before the previous slab.
      std::swap(lo_, hi_);
      lo_first_ = hi_first_;
      hi_first_ = static_cast<VertexId>(out_.vertices.size());
    }
  }

 private:
  float value(std::int32_t x, std::int32_t y, std::int32_t z) const {
    return g_.values[(ix(z) * ix(g_.ny) + ix(y)) * ix(g_.nx) + ix(x)];
  }

  void march_cube(std::int32_t x, std::int32_t y, std::int32_t z) {
    Cube c;
    c.x = x;
    c.y = y;
    int above = 0;
    for (int m = 0; m < 8; ++m) {
      const std::int32_t dx = m & 1, dy = (m >> 1) & 1, dz = (m >> 2) & 1;
      c.value[static_cast<std::size_t>(m)] = value(x + dx, y + dy, z + dz);
      above += c.value[static_cast<std::size_t>(m)] >= iso_ ? 1 : 0;
    }
    if (above == 0 || above == 8) return;
    for (int m = 0; m < 8; ++m) {
      const Vec3 d(m & 1, (m >> 1) & 1, (m >> 2) & 1);
      c.pos[static_cast<std::size_t>(m)] = g_.origin + g_.cell_m * (Vec3(x, y, z) + d);
    }
    for (const auto& tet : kTets) march_tet(c, tet);
  }

  bool is_above(const Cube& c, int m) const { return c.value[static_cast<std::size_t>(m)] >= iso_; }

  // Vertex on the lattice edge between cube corners a and b, shared through the slab maps.
  VertexId edge_vertex(const Cube& c, int a, int b) {
    if (a > b) std::swap(a, b);  // tet edges are monotone paths: a's bits are a subset of b's
    const int dir = (a ^ b) - 1;
    const std::int32_t ox = c.x + (a & 1), oy = c.y + ((a >> 1) & 1);
    const bool upper = (a & 4) != 0;
    std::vector<std::int32_t>& map = upper ? hi_ : lo_;
    std::int32_t& slot = map[(ix(oy) * ix(g_.nx) + ix(ox)) * 7 + static_cast<std::size_t>(dir)];
    if (slot >= (upper ? hi_first_ : lo_first_)) return slot;
    const double fa = c.value[static_cast<std::size_t>(a)], fb = c.value[static_cast<std::size_t>(b)];
    const double t = std::clamp((static_cast<double>(iso_) - fa) / (fb - fa), kMinT, 1.0 - kMinT);
    const Vec3& pa = c.pos[static_cast<std::size_t>(a)];
    const Vec3& pb = c.pos[static_cast<std::size_t>(b)];
    slot = static_cast<VertexId>(out_.vertices.size());
    out_.vertices.push_back(pa + t * (pb - pa));
    return slot;
  }

  void emit(VertexId a, VertexId b, VertexId c, const Vec3& up) {
    const Vec3& pa = out_.vertices[ix(a)];
    const Vec3 n = (out_.vertices[ix(b)] - pa).cross(out_.vertices[ix(c)] - pa);
    if (n.dot(up) < 0.0) std::swap(b, c);
    out_.faces.push_back(Face{a, b, c});
  }

  void march_tet(const Cube& c, const std::array<int, 4>& tet) {
    std::array<int, 4> up{}, down{};
    int nu = 0, nd = 0;
    Vec3 cu = Vec3::Zero(), cd = Vec3::Zero();
    for (int m : tet) {
      if (is_above(c, m)) {
        up[static_cast<std::size_t>(nu++)] = m;
        cu += c.pos[static_cast<std::size_t>(m)];
      } else {
        down[static_cast<std::size_t>(nd++)] = m;
        cd += c.pos[static_cast<std::size_t>(m)];
      }
    }
    if (nu == 0 || nd == 0) return;
    const Vec3 dir = cu / nu - cd / nd;
    if (nu == 1 || nd == 1) {
      const bool lone_up = nu == 1;
      const int lone = lone_up ? up[0] : down[0];
      const std::array<int, 4>& other = lone_up ? down : up;
      emit(edge_vertex(c, lone, other[0]), edge_vertex(c, lone, other[1]), edge_vertex(c, lone, other[2]), dir);
      return;
    }
    const VertexId ac = edge_vertex(c, up[0], down[0]), ad = edge_vertex(c, up[0], down[1]);
    const VertexId bd = edge_vertex(c, up[1], down[1]), bc = edge_vertex(c, up[1], down[0]);
    emit(ac, ad, bd, dir);
    emit(ac, bd, bc, dir);
  }

  const ScalarGridView& g_;
  float iso_;
  std::vector<std::int32_t>& lo_;
  std::vector<std::int32_t>& hi_;
  TriMesh& out_;
  VertexId lo_first_ = 0, hi_first_ = 0;  // ids below these are stale entries of older slabs
};

}  // namespace

void MarchingTetrahedra::extract(const ScalarGridView& grid, float iso, TriMesh& out) {
  FM_ASSERT(grid.values != nullptr && grid.nx >= 2 && grid.ny >= 2 && grid.nz >= 2, "MarchingTetrahedra: bad grid");
  out.vertices.clear();
  out.faces.clear();
  Extractor(grid, iso, lo_, hi_, out).run();
}

}  // namespace fm
