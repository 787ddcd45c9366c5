// The four face measurements of Giorgi, Pascali et al. 2016 (section 3.2; ../shared/DESIGN.md):
// Morpho_E, Morpho_G, Annuli and AB, on a face mesh with its four landmarks.
//
// Every radius is a multiple of D_eye (distance between the eye centres), so the normalised
// values (divided by D_eye, or D_eye^2 for the area) do not depend on rotation, translation or
// scale. Each measurement first checks that its largest sphere or disk stays inside the scan:
// if it reaches the mesh boundary the measurement is refused (ErrorCode::kBoundaryTooClose)
// with the distance by which the mesh falls short, instead of returning a truncated value.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "algo/core/result.h"
#include "algo/mesh/geodesic_distance.h"

namespace fm {

struct MeasurementParams {
  int steps = 20;                     // spheres / disks sampled in (0, R]
  double k_e = 1.5;                   // R_E = k_e * D_eye (Morpho_E)
  double k_g = 1.65;                  // R_G = k_g * D_eye (Morpho_G)
  double k_annulus_inner = 1.4;       // Annuli between k_inner * D_eye ...
  double k_annulus_outer = 1.55;      // ... and k_outer * D_eye
  // AB: spheres of lambda_nose * D_eye around the nose tip and lambda_chin * D_eye around the
  // chin. Default: the paper's Figure 6, AB_{1.7,1.4}, whose path runs under the chin through
  // the neck (its text's 1.6 / 1.6 puts the points on the cheeks of realistic adult heads and
  // the path across the lips: DESIGN.md).
  double lambda_nose = 1.7;
  double lambda_chin = 1.4;
  GeodesicMethod geodesic = GeodesicMethod::kExact;
  double max_snap_m = 0.005;          // landmarks farther than this from the surface are refused
};

struct SnappedLandmarks {
  FaceLandmarks on_surface;              // closest surface points
  std::array<SurfacePoint, 4> where;     // left_eye, right_eye, nose_tip, chin
  std::array<double, 4> snap_distance_m{};
};

struct AbResult {
  double length_m = 0.0;
  std::array<Vec3, 2> points{};          // [0] subject's left side, [1] right side
  // > 0: the path passes below the chin (through the neck). From an edge path that follows the
  // geodesic within about one edge length.
  double path_lowest_below_chin_m = 0.0;
  // The paper's AB runs through the neck under the chin; a path that does not pass below the
  // chin (path_lowest_below_chin_m <= 0: it crosses the lips or the cheeks) is not that
  // measurement, and a scan must not count it as trusted.
  bool below_chin = false;
  double lambda_nose = 0.0, lambda_chin = 0.0;  // the parameters it was measured with
};

struct FaceMeasurements {
  double d_eye_m = 0.0;
  double morpho_e_m = 0.0;
  std::vector<double> morpho_e_curve_m;  // steps lengths, radius i * R_E / steps
  double morpho_g_m = 0.0;
  std::vector<double> morpho_g_curve_m;
  double annuli_m2 = 0.0;
  AbResult ab;
  GeodesicMethod geodesic = GeodesicMethod::kExact;
  SnappedLandmarks landmarks;

  double morpho_e() const { return morpho_e_m / d_eye_m; }
  double morpho_g() const { return morpho_g_m / d_eye_m; }
  double annuli() const { return annuli_m2 / (d_eye_m * d_eye_m); }
  double ab_normalised() const { return ab.length_m / d_eye_m; }
};

// Snaps each landmark to its closest surface point. Error kInvalidArgument if one is farther
// than max_snap_m (the closest point of a point deep inside the head can be far from the
// intended spot) or the eyes coincide.
Result<SnappedLandmarks> snap_landmarks(const TriMesh& mesh, const FaceLandmarks& lm, double max_snap_m);

// Pre-computed per mesh: topology and geodesic solver, reused by every measurement.
class FaceMeasurer {
 public:
  explicit FaceMeasurer(const TriMesh& mesh);  // builds the topology (allocates)
  // With the mesh's topology handed over (built from these faces, e.g. by trim_to_observed):
  // the same measurements, without building it again.
  FaceMeasurer(const TriMesh& mesh, MeshTopology&& topology);

  Result<FaceMeasurements> measure(const FaceLandmarks& lm, const MeasurementParams& p);

  // The single measurements, on snapped landmarks. Each checks its own boundary condition.
  Result<double> morpho_e(const SnappedLandmarks& lm, const MeasurementParams& p, std::vector<double>& curve);
  Result<double> morpho_g(const SnappedLandmarks& lm, const MeasurementParams& p, std::vector<double>& curve);
  Result<double> annuli(const SnappedLandmarks& lm, const MeasurementParams& p);
  Result<AbResult> ab(const SnappedLandmarks& lm, const MeasurementParams& p);

  const MeshTopology& topology() const noexcept { return topo_; }

 private:
  const TriMesh& mesh_;
  MeshTopology topo_;
  GeodesicSolver geodesics_;
  std::vector<double> field_, field_b_;  // geodesic fields, reused between calls
  std::vector<VertexId> path_;
  std::vector<double> radii_;
};

}  // namespace fm
