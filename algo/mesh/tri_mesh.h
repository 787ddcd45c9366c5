// Indexed triangle mesh in double precision (metres). Faces are counter-clockwise
// seen from outside (normal = (b-a) x (c-a)). Plain data: #V vertices, #F faces.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "algo/core/types.h"

namespace fm {

using VertexId = std::int32_t;  // index into TriMesh::vertices
using FaceId = std::int32_t;    // index into TriMesh::faces
using Face = std::array<VertexId, 3>;

struct TriMesh {
  std::vector<Vec3> vertices;
  std::vector<Face> faces;

  std::size_t num_vertices() const noexcept { return vertices.size(); }
  std::size_t num_faces() const noexcept { return faces.size(); }
};

// A point on the surface: face plus barycentric weights (w0 + w1 + w2 = 1).
struct SurfacePoint {
  FaceId face = -1;
  Vec3 bary = Vec3::Zero();
};

Vec3 surface_position(const TriMesh& mesh, const SurfacePoint& p);

// Applies x -> R x + t to every vertex (R orthonormal or a scaled rotation).
void transform_mesh(TriMesh& mesh, const Eigen::Matrix3d& R, const Vec3& t);

double face_area(const TriMesh& mesh, FaceId f);
double total_area(const TriMesh& mesh);
double mean_edge_length(const TriMesh& mesh);

}  // namespace fm
