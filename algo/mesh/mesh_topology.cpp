#include "algo/mesh/mesh_topology.h"

#include <algorithm>
#include <numeric>

#include "algo/core/assert.h"

namespace fm {
namespace {

struct HalfEdge {
  VertexId lo, hi;
  FaceId face;
  std::int32_t corner;
};

bool is_degenerate(const Face& f) { return f[0] == f[1] || f[1] == f[2] || f[0] == f[2]; }

// Compressed adjacency from (key, value) pairs (keys < num_keys): offsets[k]..offsets[k+1]
// holds key k's values, ascending -- the order sorting the pairs would give, by a counting sort
// on the key (O(n + keys)) and a sort of each key's few values (a vertex has about six).
void build_csr(std::size_t num_keys, const std::vector<std::pair<std::int32_t, std::int32_t>>& pairs,
               std::vector<std::int32_t>& offsets, std::vector<std::int32_t>& values) {
  offsets.assign(num_keys + 1, 0);
  for (const auto& [k, v] : pairs) ++offsets[ix(k) + 1];
  for (std::size_t k = 0; k < num_keys; ++k) offsets[k + 1] += offsets[k];
  values.resize(pairs.size());
  std::vector<std::int32_t> cursor(offsets.begin(), offsets.end() - 1);
  for (const auto& [k, v] : pairs) values[ix(cursor[ix(k)]++)] = v;
  for (std::size_t k = 0; k < num_keys; ++k) {
    std::sort(values.begin() + offsets[k], values.begin() + offsets[k + 1]);
  }
}

std::int32_t find_root(std::vector<std::int32_t>& parent, std::int32_t x) {
  while (parent[ix(x)] != x) {
    parent[ix(x)] = parent[ix(parent[ix(x)])];
    x = parent[ix(x)];
  }
  return x;
}

}  // namespace

MeshTopology::MeshTopology(const TriMesh& mesh) {
  const std::size_t nv = mesh.num_vertices();
  const std::size_t nf = mesh.num_faces();
  // The vertices' faces, counted then filled in place: ascending, as the faces are visited in order.
  vf_offsets_.assign(nv + 1, 0);
  for (std::size_t f = 0; f < nf; ++f) {
    if (is_degenerate(mesh.faces[f])) continue;
    for (VertexId v : mesh.faces[f]) {
      FM_ASSERT(v >= 0 && ix(v) < nv, "face index out of range");
      ++vf_offsets_[ix(v) + 1];
    }
  }
  for (std::size_t v = 0; v < nv; ++v) vf_offsets_[v + 1] += vf_offsets_[v];
  vf_.resize(ix(vf_offsets_[nv]));
  std::vector<std::int32_t> cursor(vf_offsets_.begin(), vf_offsets_.end() - 1);
  for (std::size_t f = 0; f < nf; ++f) {
    if (is_degenerate(mesh.faces[f])) continue;
    for (VertexId v : mesh.faces[f]) vf_[ix(cursor[ix(v)]++)] = static_cast<FaceId>(f);
  }

  // The edges in (lo, hi) order, each face's edges and the faces of each edge: vertex by vertex
  // (lo), the half-edges of its faces whose smaller end it is, ordered by (hi, face) -- the order
  // one sort of all the half-edges by (lo, hi, face) would give, without holding them all.
  face_edges_.assign(nf, {-1, -1, -1});
  edges_.reserve(vf_.size() / 2 + 8);  // a closed mesh has half as many edges as corners
  std::vector<HalfEdge> half;          // one vertex's, reused
  for (std::size_t v = 0; v < nv; ++v) {
    half.clear();
    for (std::int32_t i = vf_offsets_[v]; i < vf_offsets_[v + 1]; ++i) {
      const FaceId f = vf_[ix(i)];
      const Face& face = mesh.faces[ix(f)];
      for (std::int32_t k = 0; k < 3; ++k) {
        const VertexId p = face[static_cast<std::size_t>(k)], q = face[static_cast<std::size_t>((k + 1) % 3)];
        if (std::min(p, q) == static_cast<VertexId>(v)) half.push_back({std::min(p, q), std::max(p, q), f, k});
      }
    }
    std::sort(half.begin(), half.end(), [](const HalfEdge& x, const HalfEdge& y) { return x.hi != y.hi ? x.hi < y.hi : x.face < y.face; });
    for (const HalfEdge& h : half) {
      if (edges_.empty() || edges_.back().v0 != h.lo || edges_.back().v1 != h.hi) {
        edges_.push_back(Edge{h.lo, h.hi, h.face, -1, 0});
      } else if (edges_.back().face_count == 1) {
        edges_.back().f1 = h.face;
      }
      ++edges_.back().face_count;
      face_edges_[ix(h.face)][static_cast<std::size_t>(h.corner)] = static_cast<EdgeId>(edges_.size() - 1);
    }
  }

  // The vertices' neighbours, counted then filled in place, each vertex's sorted.
  vv_offsets_.assign(nv + 1, 0);
  for (const Edge& e : edges_) {
    ++vv_offsets_[ix(e.v0) + 1];
    ++vv_offsets_[ix(e.v1) + 1];
  }
  for (std::size_t v = 0; v < nv; ++v) vv_offsets_[v + 1] += vv_offsets_[v];
  vv_.resize(ix(vv_offsets_[nv]));
  cursor.assign(vv_offsets_.begin(), vv_offsets_.end() - 1);
  for (const Edge& e : edges_) {
    vv_[ix(cursor[ix(e.v0)]++)] = e.v1;
    vv_[ix(cursor[ix(e.v1)]++)] = e.v0;
  }
  for (std::size_t v = 0; v < nv; ++v) std::sort(vv_.begin() + vv_offsets_[v], vv_.begin() + vv_offsets_[v + 1]);

  // Boundary loops: each boundary edge is walked in the direction its one face traverses it,
  // so the face lies on the left and the loop is oriented consistently with the surface.
  boundary_vertex_.assign(nv, 0);
  std::vector<std::pair<std::int32_t, std::int32_t>> next_pairs;
  for (const Edge& e : edges_) {
    if (e.face_count != 1) continue;
    const Face& face = mesh.faces[ix(e.f0)];
    VertexId from = e.v0, to = e.v1;
    for (std::size_t k = 0; k < 3; ++k) {
      if (face[k] == e.v1 && face[(k + 1) % 3] == e.v0) std::swap(from, to);
    }
    next_pairs.emplace_back(from, to);
    boundary_vertex_[ix(e.v0)] = 1;
    boundary_vertex_[ix(e.v1)] = 1;
  }
  std::vector<std::int32_t> next_offsets, next_values;
  build_csr(nv, next_pairs, next_offsets, next_values);
  std::vector<std::uint8_t> used(next_values.size(), 0);
  auto take_next = [&](VertexId v) -> VertexId {
    for (std::int32_t i = next_offsets[ix(v)]; i < next_offsets[ix(v) + 1]; ++i) {
      if (!used[ix(i)]) {
        used[ix(i)] = 1;
        return next_values[ix(i)];
      }
    }
    return -1;
  };
  for (std::size_t v = 0; v < nv; ++v) {
    for (;;) {
      const auto start = static_cast<VertexId>(v);
      VertexId cur = take_next(start);
      if (cur < 0) break;
      std::vector<VertexId> loop{start};
      while (cur != start && cur >= 0) {
        loop.push_back(cur);
        cur = take_next(cur);
      }
      loops_.push_back(std::move(loop));
    }
  }

  std::vector<std::int32_t> parent(nf);
  std::iota(parent.begin(), parent.end(), 0);
  for (const Edge& e : edges_) {
    if (e.f1 < 0) continue;
    const std::int32_t a = find_root(parent, e.f0), b = find_root(parent, e.f1);
    if (a != b) parent[ix(std::max(a, b))] = std::min(a, b);
  }
  face_component_.assign(nf, -1);
  std::vector<std::int32_t> root_label(nf, -1);
  for (std::size_t f = 0; f < nf; ++f) {
    if (is_degenerate(mesh.faces[f])) continue;
    const std::int32_t r = find_root(parent, static_cast<std::int32_t>(f));
    if (root_label[ix(r)] < 0) root_label[ix(r)] = num_components_++;
    face_component_[f] = root_label[ix(r)];
  }
}

std::span<const VertexId> MeshTopology::vertex_neighbors(VertexId v) const {
  const auto b = ix(vv_offsets_[ix(v)]), e = ix(vv_offsets_[ix(v) + 1]);
  return {vv_.data() + b, e - b};
}

std::span<const FaceId> MeshTopology::vertex_faces(VertexId v) const {
  const auto b = ix(vf_offsets_[ix(v)]), e = ix(vf_offsets_[ix(v) + 1]);
  return {vf_.data() + b, e - b};
}

EdgeId MeshTopology::find_edge(VertexId a, VertexId b) const {
  const VertexId lo = std::min(a, b), hi = std::max(a, b);
  const auto first = edges_.begin();
  const auto it = std::lower_bound(first, edges_.end(), std::pair{lo, hi}, [](const Edge& e, const auto& key) {
    return e.v0 != key.first ? e.v0 < key.first : e.v1 < key.second;
  });
  if (it == edges_.end() || it->v0 != lo || it->v1 != hi) return -1;
  return static_cast<EdgeId>(it - first);
}

}  // namespace fm
