// Test helpers of the surface suite: oriented samples of a generated head.
#pragma once

#include <random>
#include <vector>

#include "algo/mesh/tri_mesh.h"

namespace fm::test {

// Area-weighted vertex normals (unit).
inline std::vector<Vec3> vertex_normals(const TriMesh& m) {
  std::vector<Vec3> n(m.num_vertices(), Vec3::Zero());
  for (const Face& f : m.faces) {
    const Vec3 fn = (m.vertices[ix(f[1])] - m.vertices[ix(f[0])]).cross(m.vertices[ix(f[2])] - m.vertices[ix(f[0])]);
    for (VertexId v : f) n[ix(v)] += fn;
  }
  for (Vec3& v : n) v.normalize();
  return n;
}

// The vertices of `m` with normal.z > min_nz and y > min_y, moved along their normal by
// N(0, noise_m) (seeded), with their normals.
inline void front_samples(const TriMesh& m, double min_nz, double min_y, double noise_m, unsigned seed,
                          std::vector<Vec3>& pts, std::vector<Vec3>& nrm) {
  const std::vector<Vec3> n = vertex_normals(m);
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, noise_m);
  for (std::size_t i = 0; i < m.num_vertices(); ++i) {
    if (n[i].z() <= min_nz || m.vertices[i].y() <= min_y) continue;
    pts.push_back(m.vertices[i] + gauss(rng) * n[i]);
    nrm.push_back(n[i]);
  }
}

}  // namespace fm::test
