// Geodesic distance from a point on a triangle mesh to its vertices.
//
// Two methods:
//  - kDijkstra: shortest paths along the edge graph (the paper's method, section 3.2). It
//    over-estimates: paths zig-zag along edges (on a regular triangulated plane by up to
//    ~8 % in the worst directions, a few percent on average).
//  - kExact (default): fast marching in Dijkstra order where each triangle update unfolds the
//    two known vertices into the triangle's plane and places the virtual point source at the
//    intersection of the circles of radius d1, d2 around them (as in Novotni & Klein 2002 and
//    the one-window approximation of Surazhsky et al. 2005). For a point source on a
//    developable region this update is exact; on curved surfaces it is second-order accurate,
//    far better than the planar-front update of Kimmel & Sethian. Settled vertices are re-opened
//    when a shorter value arrives later (obtuse triangles: the straight line from the source
//    enters through a corner farther than the vertex), which makes it exact on any planar
//    triangulation. It is a marching method, not MMP: measured error on 1 mm meshes is 0 on
//    planes and cylinders and about 0.12 % at most on a sphere of radius 80 mm (tests/algo/mesh).
//
// Build once per mesh; each query reuses the solver's buffers (no allocation after the first
// query of a mesh). Not thread-safe: one solver per thread. Deterministic.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "algo/mesh/mesh_topology.h"

namespace fm {

enum class GeodesicMethod : std::uint8_t { kExact, kDijkstra };

const char* geodesic_method_name(GeodesicMethod m) noexcept;

class GeodesicSolver {
 public:
  static constexpr double kInfinity = std::numeric_limits<double>::infinity();
  // Relative improvement below which a settled vertex is not re-opened (rounding noise).
  static constexpr double kReopenTolerance = 1e-9;

  // Borrows mesh and topo for its lifetime. Pre: topo built from mesh.
  GeodesicSolver(const TriMesh& mesh, const MeshTopology& topo);

  // Distances (metres) from `source` to every vertex. Propagation stops once the front passes
  // `max_distance_m`; vertices not reached by then are kInfinity. `dist` is resized to #V.
  // Pre: source.face valid. Cost O(n log n) in the vertices reached.
  void distances_from(const SurfacePoint& source, double max_distance_m, GeodesicMethod method,
                      std::vector<double>& dist);

  // Shortest path between two surface points. `path` receives the vertices of an edge path
  // that follows it (greedy descent of the distance fields, within about one edge length of the
  // geodesic), from a's face to b's face.
  //  - kExact: one front from a, stopped once b's face is settled; b is unfolded into its face.
  //  - kDijkstra: two fronts, one from each end, meeting in the middle (about half the area of
  //    one front). Exact for the edge-graph metric, where every path runs through vertices.
  // `field_a`, `field_b` are work buffers (partial fields). Returns kInfinity if unreachable.
  double distance_between(const SurfacePoint& a, const SurfacePoint& b, GeodesicMethod method,
                          std::vector<double>& field_a, std::vector<double>& field_b, std::vector<VertexId>& path);

  // Distance at a surface point, from a vertex field computed by distances_from() with the same
  // method: the exact method unfolds the point into its face against each pair of corners.
  double distance_at(const std::vector<double>& dist, const SurfacePoint& p, GeodesicMethod method) const;

 private:
  struct HeapEntry {
    double d;
    VertexId v;
    bool operator>(const HeapEntry& o) const { return d != o.d ? d > o.d : v > o.v; }
  };
  // One propagating front: its heap, settled flags and the field it writes.
  struct Front {
    std::vector<HeapEntry> heap;
    std::vector<std::uint8_t> settled;
    std::vector<double>* dist = nullptr;
    double top() const { return heap.empty() ? kInfinity : heap.front().d; }
  };
  void seed(const SurfacePoint& source, Front& front);
  void offer(Front& front, VertexId v, double d);
  void drop_stale(Front& front);  // afterwards top() is the next vertex's true distance
  // Settles the nearest open vertex and relaxes its neighbours; -1 when the front is exhausted.
  VertexId settle_next(Front& front, GeodesicMethod method);
  void relax_from(Front& front, VertexId v, GeodesicMethod method);
  static void clear_unsettled(Front& front);
  double one_sided_distance(const SurfacePoint& a, const SurfacePoint& b, GeodesicMethod method,
                            std::vector<double>& field_a, std::vector<VertexId>& path);
  double two_sided_distance(const SurfacePoint& a, const SurfacePoint& b, GeodesicMethod method,
                            std::vector<double>& field_a, std::vector<double>& field_b, std::vector<VertexId>& path);
  // Appends the greedy descent of `field` from v (v included) to the field's minimum.
  void descend(const std::vector<double>& field, VertexId v, std::vector<VertexId>& path) const;

  const TriMesh& mesh_;
  const MeshTopology& topo_;
  Front front_a_, front_b_;
};

// Distance to x3 in the plane of triangle (x1, x2, x3) from a point source whose distances to
// x1 and x2 are d1 and d2, the source lying on the far side of edge x1x2. Returns kInfinity
// when the circles do not meet or the straight ray from the source to x3 misses the edge.
double unfolded_point_source_distance(const Vec3& x1, const Vec3& x2, const Vec3& x3, double d1, double d2);

}  // namespace fm
