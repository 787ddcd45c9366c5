#include "algo/pose/face_model.h"

#include <Eigen/Eigenvalues>

namespace fm::pose {

Result<FaceModel> make_face_model(std::span<const Vec3> points_head, const Vec3& chin_head,
                                  std::span<const FaceRegion> regions, const FaceModelParams& p) {
  if (!regions.empty() && regions.size() != points_head.size()) {
    return make_error(ErrorCode::kInvalidArgument, "face model: regions and points differ in number");
  }
  FaceModel m;
  m.spacing_m = p.spacing_m;
  const double r2 = static_cast<double>(p.normal_radius_m) * static_cast<double>(p.normal_radius_m);
  for (std::size_t k = 0; k < points_head.size(); ++k) {
    const Vec3& x = points_head[k];
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    int n = 0;
    for (const Vec3& y : points_head) {
      if ((y - x).squaredNorm() <= r2) {
        mean += y;
        ++n;
      }
    }
    if (n < p.min_neighbours) continue;
    mean /= n;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const Vec3& y : points_head) {
      if ((y - x).squaredNorm() <= r2) cov += (y - mean) * (y - mean).transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    Eigen::Vector3d nrm = es.eigenvectors().col(0);
    const Eigen::Vector3d axis_point(0.0, x.y(), -0.02);
    if (nrm.dot(x - axis_point) < 0) nrm = -nrm;
    m.points.push_back(x.cast<float>());
    m.normals.push_back(nrm.normalized().cast<float>());
    m.region.push_back(!regions.empty()                                ? regions[k]
                       : x.y() < chin_head.y() - p.neck_below_chin_m ? FaceRegion::kNeck
                                                                     : FaceRegion::kFace);
  }
  if (m.points.size() < 100) return make_error(ErrorCode::kInvalidArgument, "face model: fewer than 100 usable points");
  return m;
}

}  // namespace fm::pose
