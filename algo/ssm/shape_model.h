// Statistical shape model of the face and neck (point distribution model, Cootes et al. 1995;
// the paper's section 3.1.5): Q = Q_mean + W b over P model points, built by PCA from meshes in
// correspondence (same vertex count, vertex i = the same anatomical point on every mesh).
//
// The model points are a subsample of the template's vertices in the region a scan sees (the
// face and the front of the neck around the nose tip), followed by the four landmarks, which
// are PCA rows like any other point: each training mesh brings its own landmarks, so the fitted
// landmarks follow the shape (and their correlation with it) instead of a fixed barycentric
// spot. Model frame: the training meshes' frame after generalised Procrustes alignment to the
// first mesh (metres, mean size; for generator heads +y up, +z out of the face, origin near the
// head centre).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "algo/core/result.h"
#include "algo/core/types.h"
#include "algo/mesh/tri_mesh.h"

namespace fm::ssm {

inline constexpr std::int32_t kNumLandmarks = 4;  // left_eye, right_eye, nose_tip, chin (FaceLandmarks order)

struct ShapeModel {
  std::int32_t num_surface_points = 0;  // P - kNumLandmarks; rows 3i..3i+2 of mean/modes are point i
  Eigen::VectorXd mean;                 // 3P: surface points, then the 4 landmarks (metres)
  Eigen::MatrixXd modes;                // 3P x K, orthonormal columns, by decreasing variance
  Eigen::VectorXd variances;            // K, m^2 (eigenvalues of the sample covariance, divisor n - 1)
  std::vector<VertexId> template_vertex;  // per surface point: the template vertex it samples
  std::int32_t training_count = 0;

  std::int32_t num_points() const noexcept { return num_surface_points + kNumLandmarks; }
  std::int32_t num_modes() const noexcept { return static_cast<std::int32_t>(modes.cols()); }
  // Point i of the instance mean + modes(:, 0..b.size()-1) b. Pre: b.size() <= K, 0 <= i < P.
  Vec3 point(std::int32_t i, const Eigen::VectorXd& b) const;
  FaceLandmarks landmarks(const Eigen::VectorXd& b) const;
};

// Structural check of a model from anywhere (a file): sizes agree, values finite, variances
// positive and non-increasing, at least one mode. Errors: kInvalidArgument with what is wrong.
Status validate_shape_model(const ShapeModel& m);

struct ShapeModelParams {
  // Region on the first training mesh: vertices within region_radius_factor x D_eye of its nose
  // tip whose normal has a z component above min_normal_z (+z out of the face), which keeps the
  // face, the jaw and the front of the neck and drops the ears and the back of the head.
  double region_radius_factor = 1.6;
  double min_normal_z = -0.5;
  double subsample_cell_m = 0.004;   // one model point per cube of this size (the vertex nearest its centre)
  std::int32_t max_modes = 30;
  double variance_kept = 0.999;      // keep the fewest modes that explain this share (at most max_modes)
  std::int32_t procrustes_iterations = 5;
};

// The model's surface points on the first training mesh: region, then one vertex per cell.
std::vector<VertexId> select_model_region(const TriMesh& first, const FaceLandmarks& first_landmarks,
                                          const ShapeModelParams& params = {});

// The 3P sample vector of a mesh in correspondence with the template (the vertices
// template_vertex, then the landmarks), in the mesh's own frame.
// Pre: every template_vertex < #V of mesh.
Eigen::VectorXd sample_vector(std::span<const VertexId> template_vertex, const TriMesh& mesh, const FaceLandmarks& lm);

// PCA over sample vectors (sample_vector() of each training mesh); the same method as below.
// Errors: kInvalidArgument (fewer than 3 samples, sizes differ, fewer than 50 points).
Result<ShapeModel> build_shape_model_from_samples(std::vector<VertexId> template_vertex,
                                                  std::span<const Eigen::VectorXd> samples,
                                                  const ShapeModelParams& params = {});

// PCA over `meshes` (in correspondence) with their landmarks (same frame as each mesh).
// Generalised Procrustes (similarity) aligns the shapes to the first one's frame, then the
// modes are the eigenvectors of the Gram matrix of the centred shapes (n x n, n = #meshes).
// Errors: kInvalidArgument (fewer than 3 meshes, sizes differ, vertex counts differ, region
// empty or smaller than 50 points). Cost O(n^2 P + n^3). Allocates. Deterministic.
Result<ShapeModel> build_shape_model(std::span<const TriMesh> meshes, std::span<const FaceLandmarks> landmarks,
                                     const ShapeModelParams& params = {});

// The shape vector b (first K' modes, K' <= K) that best explains `points` (3P, model frame,
// already aligned): b = W^T (x - mean), the least-squares projection. For tests and tools.
Eigen::VectorXd project_to_model(const ShapeModel& m, const Eigen::VectorXd& points, std::int32_t num_modes);

}  // namespace fm::ssm
