#include "algo/ssm/shape_model.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "algo/core/assert.h"
#include "algo/ssm/similarity.h"

namespace fm::ssm {
namespace {

std::vector<Vec3> vertex_normals(const TriMesh& m) {
  std::vector<Vec3> n(m.num_vertices(), Vec3::Zero());
  for (const Face& f : m.faces) {
    const Vec3 a = m.vertices[ix(f[0])], b = m.vertices[ix(f[1])], c = m.vertices[ix(f[2])];
    const Vec3 fn = (b - a).cross(c - a);  // area-weighted
    for (VertexId v : f) n[ix(v)] += fn;
  }
  for (Vec3& v : n) {
    const double len = v.norm();
    if (len > 0.0) v /= len;
  }
  return n;
}

}  // namespace

// The region's vertices, one per cell (the vertex nearest the cell centre; lowest id on ties).
std::vector<VertexId> select_model_region(const TriMesh& mesh, const FaceLandmarks& lm, const ShapeModelParams& p) {
  const std::vector<Vec3> normals = vertex_normals(mesh);
  const double radius = p.region_radius_factor * (lm.left_eye - lm.right_eye).norm();
  using Key = std::tuple<std::int64_t, std::int64_t, std::int64_t, double, VertexId>;
  std::vector<Key> keys;
  for (std::size_t i = 0; i < mesh.num_vertices(); ++i) {
    const Vec3& v = mesh.vertices[i];
    if ((v - lm.nose_tip).norm() > radius || normals[i].z() < p.min_normal_z) continue;
    const Vec3 c = (v - lm.nose_tip) / p.subsample_cell_m;
    const Eigen::Vector3d f(std::floor(c.x()), std::floor(c.y()), std::floor(c.z()));
    const double d = (c - f - Vec3::Constant(0.5)).squaredNorm();
    keys.emplace_back(static_cast<std::int64_t>(f.x()), static_cast<std::int64_t>(f.y()),
                      static_cast<std::int64_t>(f.z()), d, static_cast<VertexId>(i));
  }
  std::sort(keys.begin(), keys.end());
  std::vector<VertexId> out;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (i > 0 && std::get<0>(keys[i]) == std::get<0>(keys[i - 1]) && std::get<1>(keys[i]) == std::get<1>(keys[i - 1]) &&
        std::get<2>(keys[i]) == std::get<2>(keys[i - 1])) {
      continue;
    }
    out.push_back(std::get<4>(keys[i]));
  }
  std::sort(out.begin(), out.end());
  return out;
}

namespace {

std::span<const Vec3> as_points(const Eigen::VectorXd& x) {
  return {reinterpret_cast<const Vec3*>(x.data()), static_cast<std::size_t>(x.size() / 3)};
}

Eigen::VectorXd transformed(const Similarity& T, const Eigen::VectorXd& x) {
  Eigen::VectorXd y(x.size());
  for (Eigen::Index i = 0; i < x.size(); i += 3) y.segment<3>(i) = T.apply(x.segment<3>(i));
  return y;
}

bool all_finite(const Eigen::MatrixXd& m) { return m.allFinite(); }

}  // namespace

Vec3 ShapeModel::point(std::int32_t i, const Eigen::VectorXd& b) const {
  const Eigen::Index r = 3 * static_cast<Eigen::Index>(i);
  Vec3 p = mean.segment<3>(r);
  if (b.size() > 0) p += modes.block(r, 0, 3, b.size()) * b;
  return p;
}

FaceLandmarks ShapeModel::landmarks(const Eigen::VectorXd& b) const {
  const std::int32_t s = num_surface_points;
  return {point(s, b), point(s + 1, b), point(s + 2, b), point(s + 3, b)};
}

Status validate_shape_model(const ShapeModel& m) {
  auto bad = [](const std::string& what) { return make_error(ErrorCode::kInvalidArgument, "shape model: " + what); };
  if (m.num_surface_points < 50) return bad("fewer than 50 surface points");
  const Eigen::Index n3 = 3 * static_cast<Eigen::Index>(m.num_points());
  if (m.mean.size() != n3) return bad("mean has " + std::to_string(m.mean.size()) + " values, expected " + std::to_string(n3));
  if (m.modes.rows() != n3) return bad("modes have the wrong row count");
  if (m.modes.cols() < 1) return bad("no modes");
  if (m.variances.size() != m.modes.cols()) return bad("variance count differs from the mode count");
  if (m.template_vertex.size() != static_cast<std::size_t>(m.num_surface_points)) return bad("template vertex count");
  if (!all_finite(m.mean) || !all_finite(m.modes) || !all_finite(m.variances)) return bad("non-finite value");
  for (Eigen::Index k = 0; k < m.variances.size(); ++k) {
    if (!(m.variances[k] > 0.0)) return bad("variance " + std::to_string(k) + " is not positive");
    if (k > 0 && m.variances[k] > m.variances[k - 1] * (1.0 + 1e-9)) return bad("variances are not sorted");
  }
  for (VertexId v : m.template_vertex) {
    if (v < 0) return bad("negative template vertex");
  }
  return {};
}

Eigen::VectorXd sample_vector(std::span<const VertexId> template_vertex, const TriMesh& mesh, const FaceLandmarks& lm) {
  Eigen::VectorXd x(3 * static_cast<Eigen::Index>(template_vertex.size() + kNumLandmarks));
  for (std::size_t i = 0; i < template_vertex.size(); ++i) {
    FM_ASSERT(template_vertex[i] >= 0 && ix(template_vertex[i]) < mesh.num_vertices(), "sample_vector: mesh smaller than the template");
    x.segment<3>(3 * static_cast<Eigen::Index>(i)) = mesh.vertices[ix(template_vertex[i])];
  }
  const Eigen::Index s = 3 * static_cast<Eigen::Index>(template_vertex.size());
  x.segment<3>(s) = lm.left_eye;
  x.segment<3>(s + 3) = lm.right_eye;
  x.segment<3>(s + 6) = lm.nose_tip;
  x.segment<3>(s + 9) = lm.chin;
  return x;
}

Eigen::VectorXd project_to_model(const ShapeModel& m, const Eigen::VectorXd& points, std::int32_t num_modes) {
  FM_ASSERT(num_modes >= 0 && num_modes <= m.num_modes(), "project_to_model: mode count");
  return m.modes.leftCols(num_modes).transpose() * (points - m.mean);
}

Result<ShapeModel> build_shape_model(std::span<const TriMesh> meshes, std::span<const FaceLandmarks> landmarks,
                                     const ShapeModelParams& params) {
  auto bad = [](const std::string& what) { return make_error(ErrorCode::kInvalidArgument, "build_shape_model: " + what); };
  if (meshes.size() < 3) return bad("need at least 3 meshes, got " + std::to_string(meshes.size()));
  if (landmarks.size() != meshes.size()) return bad("one landmark set per mesh is needed");
  for (std::size_t i = 1; i < meshes.size(); ++i) {
    if (meshes[i].num_vertices() != meshes[0].num_vertices()) {
      return bad("mesh " + std::to_string(i) + " has " + std::to_string(meshes[i].num_vertices()) +
                 " vertices, the first has " + std::to_string(meshes[0].num_vertices()) + " (not in correspondence)");
    }
  }
  if (meshes[0].faces.empty()) return bad("the first mesh has no faces");
  if (!(params.subsample_cell_m > 0.0)) return bad("bad params");
  std::vector<VertexId> region = select_model_region(meshes[0], landmarks[0], params);
  std::vector<Eigen::VectorXd> samples(meshes.size());
  for (std::size_t i = 0; i < meshes.size(); ++i) samples[i] = sample_vector(region, meshes[i], landmarks[i]);
  return build_shape_model_from_samples(std::move(region), samples, params);
}

Result<ShapeModel> build_shape_model_from_samples(std::vector<VertexId> template_vertex,
                                                  std::span<const Eigen::VectorXd> shapes,
                                                  const ShapeModelParams& params) {
  auto bad = [](const std::string& what) { return make_error(ErrorCode::kInvalidArgument, "build_shape_model: " + what); };
  if (shapes.size() < 3) return bad("need at least 3 training shapes, got " + std::to_string(shapes.size()));
  if (template_vertex.size() < 50) return bad("the region holds fewer than 50 points");
  const auto n3 = 3 * static_cast<Eigen::Index>(template_vertex.size() + kNumLandmarks);
  for (const auto& x : shapes) {
    if (x.size() != n3) return bad("a training shape has the wrong size");
    if (!x.allFinite()) return bad("a training shape has a non-finite coordinate");
  }
  if (params.max_modes < 1 || !(params.variance_kept > 0.0)) return bad("bad params");
  ShapeModel m;
  m.template_vertex = std::move(template_vertex);
  m.num_surface_points = static_cast<std::int32_t>(m.template_vertex.size());
  const std::size_t n = shapes.size();
  // Generalised Procrustes: align to the reference, re-estimate the mean, pin the gauge to shape 0.
  Eigen::VectorXd ref = shapes[0];
  std::vector<Eigen::VectorXd> aligned(shapes.begin(), shapes.end());
  Eigen::VectorXd mean = ref;
  for (std::int32_t it = 0; it < std::max(1, params.procrustes_iterations); ++it) {
    mean.setZero();
    for (std::size_t i = 0; i < n; ++i) {
      aligned[i] = transformed(umeyama(as_points(shapes[i]), as_points(ref), {}, true), shapes[i]);
      mean += aligned[i];
    }
    mean /= static_cast<double>(n);
    ref = transformed(umeyama(as_points(mean), as_points(shapes[0]), {}, true), mean);
  }
  for (std::size_t i = 0; i < n; ++i) aligned[i] = transformed(umeyama(as_points(shapes[i]), as_points(ref), {}, true), shapes[i]);
  mean.setZero();
  for (const auto& a : aligned) mean += a;
  mean /= static_cast<double>(n);
  Eigen::MatrixXd X(static_cast<Eigen::Index>(n), mean.size());
  for (std::size_t i = 0; i < n; ++i) X.row(static_cast<Eigen::Index>(i)) = (aligned[i] - mean).transpose();
  const Eigen::MatrixXd gram = X * X.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gram);
  if (eig.info() != Eigen::Success) return make_error(ErrorCode::kNumerical, "build_shape_model: eigen decomposition failed");
  const Eigen::VectorXd lambda = eig.eigenvalues().reverse();
  const double total = std::max(lambda.sum(), 0.0);
  if (!(total > 0.0)) return bad("the training shapes are all identical");
  std::int32_t k = 0;
  double kept = 0.0;
  const auto max_k = std::min<std::int64_t>(params.max_modes, static_cast<std::int64_t>(n) - 1);
  while (k < max_k && lambda[k] > 1e-12 * total && kept < params.variance_kept * total) kept += lambda[k++];
  m.mean = mean;
  m.modes.resize(mean.size(), k);
  m.variances.resize(k);
  for (std::int32_t j = 0; j < k; ++j) {
    const Eigen::VectorXd u = eig.eigenvectors().col(static_cast<Eigen::Index>(n) - 1 - j);
    Eigen::VectorXd w = X.transpose() * u;
    w /= w.norm();
    // Sign convention (determinism across eigen solvers): the largest-magnitude entry is positive.
    Eigen::Index imax = 0;
    w.cwiseAbs().maxCoeff(&imax);
    if (w[imax] < 0.0) w = -w;
    m.modes.col(j) = w;
    m.variances[j] = lambda[j] / static_cast<double>(n - 1);
  }
  m.training_count = static_cast<std::int32_t>(n);
  return m;
}

}  // namespace fm::ssm
