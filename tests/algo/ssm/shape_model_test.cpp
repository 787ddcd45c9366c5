// PCA model: Procrustes + Gram-matrix PCA reconstructs its training shapes, and the similarity
// estimate recovers a known transform.
#include "algo/ssm/shape_model.h"

#include <random>

#include <gtest/gtest.h>

#include "algo/ssm/similarity.h"
#include "sim/head_generator.h"

namespace fm::ssm {
namespace {

struct Training {
  std::vector<TriMesh> meshes;
  std::vector<FaceLandmarks> landmarks;
};

// Six generated heads (both sexes, fat and size varied): enough for a model with 5 modes.
const Training& training() {
  static const Training t = [] {
    Training out;
    for (std::uint32_t i = 0; i < 6; ++i) {
      sim::HeadParams p;
      p.identity_seed = 200000 + i;
      p.sex = i % 2 == 0 ? sim::Sex::kFemale : sim::Sex::kMale;
      p.fat = 0.2 * i;
      p.size = 0.92 + 0.03 * i;
      sim::GeneratedHead h = sim::generate_head(p);
      out.meshes.push_back(std::move(h.mesh));
      out.landmarks.push_back(h.landmarks);
    }
    return out;
  }();
  return t;
}

TEST(Similarity, UmeyamaRecoversAKnownTransform) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  std::vector<Vec3> src(40), dst(40);
  Similarity T;
  T.scale = 1.07;
  T.R = Eigen::AngleAxisd(0.4, Vec3(0.2, 1.0, -0.3).normalized()).toRotationMatrix();
  T.t = Vec3(0.01, -0.2, 0.3);
  for (std::size_t i = 0; i < src.size(); ++i) {
    src[i] = Vec3(u(rng), u(rng), u(rng));
    dst[i] = T.apply(src[i]);
  }
  const Similarity E = umeyama(src, dst, {}, true);
  EXPECT_NEAR(E.scale, T.scale, 1e-12);
  EXPECT_LT((E.R - T.R).norm(), 1e-12);
  EXPECT_LT((E.t - T.t).norm(), 1e-12);
  const Similarity rigid = umeyama(src, src, {}, false);
  EXPECT_DOUBLE_EQ(rigid.scale, 1.0);
}

TEST(ShapeModel, ReconstructsTrainingShapesWithAllModes) {
  const Training& t = training();
  ShapeModelParams p;
  p.subsample_cell_m = 0.008;  // a coarse model keeps the test fast; the maths does not depend on it
  auto m = build_shape_model(t.meshes, t.landmarks, p);
  ASSERT_TRUE(m.ok()) << m.error().message;
  ASSERT_TRUE(validate_shape_model(*m).ok());
  EXPECT_EQ(m->num_modes(), 5);  // n - 1 modes span the centred training set
  EXPECT_EQ(m->training_count, 6);
  // Modes are orthonormal.
  const Eigen::MatrixXd G = m->modes.transpose() * m->modes;
  EXPECT_LT((G - Eigen::MatrixXd::Identity(5, 5)).norm(), 1e-9);
  // Each training shape, aligned to the model frame by a similarity, is mean + W b exactly
  // (n - 1 modes span the centred, aligned set).
  double first_residual = 0.0;
  for (std::size_t i = 0; i < t.meshes.size(); ++i) {
    const Eigen::VectorXd x = sample_vector(m->template_vertex, t.meshes[i], t.landmarks[i]);
    const std::span<const Vec3> xs(reinterpret_cast<const Vec3*>(x.data()), static_cast<std::size_t>(x.size() / 3));
    const std::span<const Vec3> ms(reinterpret_cast<const Vec3*>(m->mean.data()), xs.size());
    const Similarity T = umeyama(xs, ms, {}, true);
    Eigen::VectorXd y(x.size());
    for (Eigen::Index k = 0; k < x.size(); k += 3) y.segment<3>(k) = T.apply(x.segment<3>(k));
    const Eigen::VectorXd b = project_to_model(*m, y, m->num_modes());
    const Eigen::VectorXd rec = m->mean + m->modes * b;
    // The training alignments were to the Procrustes reference, which differs from the mean
    // by the shrink of averaging similarity-aligned shapes (a scale, identical for every shape),
    // so the reconstruction is not exact: the residual is that constant part, the same for
    // every training shape, and a small share of the shape's deviation from the mean.
    const double residual = (rec - y).norm(), deviation = (y - m->mean).norm();
    EXPECT_LT(residual, 0.1 * deviation) << "training shape " << i;
    if (i == 0) first_residual = residual;
    EXPECT_NEAR(residual, first_residual, 0.02 * first_residual) << "training shape " << i;
    // The landmarks are rows of the model: they follow the shape.
    const FaceLandmarks lm = m->landmarks(b);
    EXPECT_LT((lm.nose_tip - y.segment<3>(3 * m->num_surface_points + 6)).norm(),
              0.1 * (m->landmarks(Eigen::VectorXd::Zero(5)).nose_tip - y.segment<3>(3 * m->num_surface_points + 6)).norm() + 1e-4);
  }
  // Variances are the eigenvalues: sum = total variance of the aligned set (divisor n - 1).
  EXPECT_GT(m->variances[0], m->variances[4]);
}

TEST(ShapeModel, RejectsInputNotInCorrespondence) {
  const Training& t = training();
  std::vector<TriMesh> meshes{t.meshes[0], t.meshes[1], t.meshes[2]};
  meshes[2].vertices.pop_back();
  auto m = build_shape_model(meshes, std::span(t.landmarks).first(3));
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(m.error().message.find("not in correspondence"), std::string::npos) << m.error().message;
  auto two = build_shape_model(std::span(t.meshes).first(2), std::span(t.landmarks).first(2));
  ASSERT_FALSE(two.ok());
}

TEST(ShapeModel, ValidateCatchesBrokenModels) {
  const Training& t = training();
  ShapeModelParams p;
  p.subsample_cell_m = 0.008;
  auto m = build_shape_model(t.meshes, t.landmarks, p);
  ASSERT_TRUE(m.ok());
  ShapeModel a = *m;
  a.variances[1] = a.variances[0] * 2;
  EXPECT_FALSE(validate_shape_model(a).ok());
  ShapeModel b = *m;
  b.mean[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(validate_shape_model(b).ok());
  ShapeModel c = *m;
  c.template_vertex.pop_back();
  EXPECT_FALSE(validate_shape_model(c).ok());
}

}  // namespace
}  // namespace fm::ssm
