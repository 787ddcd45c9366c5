#include "algo/mesh/tri_mesh.h"

#include <Eigen/Geometry>

namespace fm {

Vec3 surface_position(const TriMesh& mesh, const SurfacePoint& p) {
  const Face& f = mesh.faces[ix(p.face)];
  return p.bary[0] * mesh.vertices[ix(f[0])] +
         p.bary[1] * mesh.vertices[ix(f[1])] +
         p.bary[2] * mesh.vertices[ix(f[2])];
}

void transform_mesh(TriMesh& mesh, const Eigen::Matrix3d& R, const Vec3& t) {
  for (Vec3& v : mesh.vertices) v = R * v + t;
}

double face_area(const TriMesh& mesh, FaceId f) {
  const Face& face = mesh.faces[ix(f)];
  const Vec3& a = mesh.vertices[ix(face[0])];
  const Vec3& b = mesh.vertices[ix(face[1])];
  const Vec3& c = mesh.vertices[ix(face[2])];
  return 0.5 * (b - a).cross(c - a).norm();
}

double total_area(const TriMesh& mesh) {
  double sum = 0.0;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) sum += face_area(mesh, static_cast<FaceId>(f));
  return sum;
}

double mean_edge_length(const TriMesh& mesh) {
  if (mesh.faces.empty()) return 0.0;
  double sum = 0.0;
  for (const Face& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      sum += (mesh.vertices[ix(f[static_cast<std::size_t>(k)])] -
              mesh.vertices[ix(f[static_cast<std::size_t>((k + 1) % 3)])])
                 .norm();
    }
  }
  return sum / (3.0 * static_cast<double>(mesh.faces.size()));
}

}  // namespace fm
