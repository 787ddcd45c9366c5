// Fitting the face shape model to a scan (the paper's section 3.1.5): the landmarks of the
// fitted model, projected onto the scan, label the mesh with no manual step.
//
// Method (active shape model fitting with an ICP-like alternation, Cootes et al. 1995; Blanz &
// Vetter 1999 for the MAP shape step): the model instance x_i = s R (mean_i + W_i b) + t is
// matched to the closest points c_i of the scan; pairs on the scan's boundary faces (the scan is
// partial: face and neck only) or beyond a distance that shrinks with the residual are dropped,
// and of the rest only the closest `trim_keep` share is used (trimmed ICP, Chetverikov et al.
// 2002). Then, in turn: the pose (similarity: a linearised point-to-plane step with a small
// point-to-point term) and the shape b, the MAP estimate under the PCA prior
// (W'MW + sigma^2 Lambda^-1) b = W'M e, with b_k clamped to +-max_b_sd sd. Coarse to fine: few
// points and modes first, then more (FitLevel). The initial pose: s = 1, a small grid of pitch
// and yaw angles, each placing the model's nose tip on the scan's most anterior point in that
// direction, refined by a few pose-only iterations and ranked by their close pairs; the best
// few that put the model's nose in different places are each fitted through the levels, and
// the fit with the largest inlier share wins (FitParams::starts; fit_shape_model_starts returns
// each, and the scan chooses among them by the trust rule: choose_start, fit_trust.h).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "algo/core/result.h"
#include "algo/mesh/tri_mesh.h"
#include "algo/ssm/nonrigid_icp.h"
#include "algo/ssm/shape_model.h"
#include "algo/ssm/similarity.h"

namespace fm::ssm {

struct FitLevel {
  std::int32_t points = 0;      // model surface points used (0 = all)
  std::int32_t modes = 0;       // shape modes estimated (0 = pose only; beyond K = all)
  std::int32_t iterations = 0;
};

struct FitParams {
  std::vector<FitLevel> levels{{400, 0, 5}, {800, 6, 6}, {1600, 15, 5}, {0, 1000, 3}};
  std::vector<double> initial_pitch_deg{-20.0, -10.0, 0.0, 10.0, 20.0};
  std::vector<double> initial_yaw_deg{0.0};
  // Of the initial poses, best first, the first `starts` whose model noses lie more than
  // start_separation_m apart are each fitted through the levels; the largest inlier share wins
  // (fit_shape_model; see fit_shape_model_starts).
  std::int32_t starts = 3;
  double start_separation_m = 0.02;
  // The similarity's scale is kept within these (the model's mean head is 1): adult heads span
  // about +-10 % (4 % sd) about their mean, the foreign family's statures x sizes 0.72-1.44.
  double min_scale = 0.7, max_scale = 1.45;
  std::int32_t initial_points = 200;
  std::int32_t initial_iterations = 5;
  double initial_max_distance_m = 0.02;   // pairs beyond this are rejected at the start
  double min_max_distance_m = 0.008;      // the rejection distance shrinks to max(this, 3 rms)
  double trim_keep = 0.95;                // share of the surviving pairs used (the closest ones)
  double point_to_point_weight = 0.1;     // metric n n' + w I (pure point-to-plane slides)
  double noise_sigma_m = 0.0004;          // scan noise + model error per point: the prior's weight
  double max_b_sd = 3.0;                  // |b_k| <= max_b_sd sqrt(lambda_k)
  double inlier_distance_m = 0.004;       // final pairs closer than this count as inliers
  double landmark_max_projection_m = 0.01;  // a fitted landmark farther from the scan is not projected
  double confidence_radius_m = 0.02;      // model points this close to a landmark vouch for it
  // Anatomical refinement on the scan's own geometry (issue 14: the landmarks' definitions, not
  // the model's guess): the nose tip is the most anterior scan point (along the fitted model's
  // +z) within nose_search_radius_m of the fitted nose tip -- the global maximum there, refined
  // below the vertex spacing (nose_apex_sigma_m) --; the chin (pogonion) the lowest maximum of the mid-sagittal
  // profile (normal = the model's +x, through the point between the eyes if they were found on
  // the geometry, else through the nose tip; +-midline_halfwidth_m) from which the profile falls
  // into the neck (or, its underside unseen, at which it ends), i.e. the most anterior point of
  // the chin below the lips; if the profile has none, the most anterior scan point on that plane within
  // chin_search_radius_m of the fitted chin. Off: plain projection. (The eyes are not the most
  // anterior point of their region -- on a deep-set eye that is a lid --; see refine_eyes.)
  bool refine_nose_and_chin = true;
  double nose_search_radius_m = 0.03;
  // The nose tip below the vertex spacing: the apex of the paraboloid fitted about the most
  // anterior vertex with Gaussian weights of this sd (paraboloid_apex; 0: the vertex itself).
  // On 57 foreign and 20 of our recordings, each reconstructed twice (Poisson lattices a fraction
  // of a cell apart), the two scans' nose tips lay 1.02 / 0.75 mm apart on average with the
  // vertex, 0.36 / 0.14 mm with 2 mm (3 mm: 0.13 / 0.10, but our heads' error 1.31 -> 1.46 mm);
  // the trusted scans' mean errors 1.27 -> 1.15 mm (foreign), 1.31 -> 1.19 mm (ours).
  double nose_apex_sigma_m = 0.002;
  double chin_search_radius_m = 0.01;
  double midline_halfwidth_m = 0.0015;
  // Eyes on the scan's own geometry (issue 14): the landmark is the surface point in front of
  // the eyeball's centre along the face's forward axis -- the apex of the eyeball (or its
  // cornea) in an open eye, of the lid that hugs it in a closed one. Either is a dome: a local
  // maximum of the face's height h = z.p about which eight rays of eye_dome_scale_m, in four
  // opposite pairs, fall by at least eye_min_dome_m on each pair's mean (a curvature radius
  // below scale^2 / (2 min_dome), about 23 mm: an eyeball's 12 mm and a cornea's 8 mm pass, a
  // brow ridge or the nose bridge, flat along one direction, and a cheekbone, broad, do not;
  // the mean over opposite rays does not see a tilt of the fitted frame), the least pair by at
  // most eye_max_dome_m, no ray by more than 3 mm (off a glasses frame's rim), or meet the edge
  // of a lid first (a rise of 1.5 mm: a deep-set eye's apex lies against it); at least three
  // rays must fall. The search: a height field of the scan (front-most surface, eye_cell_m
  // cells) within eye_search_radius_m of each registered eye estimate, more than
  // eye_min_lateral_m from the nose tip's mid-sagittal plane; of the two sides' domes the pair
  // with the most falling rays, then the most symmetric about that plane. None on either side:
  // the eyes stay at their projections, not found on the geometry (ShapeFit::on_geometry).
  bool refine_eyes = true;
  double eye_search_radius_m = 0.020;
  double eye_dome_scale_m = 0.004;
  double eye_min_dome_m = 0.00035;
  double eye_max_dome_m = 0.0020;   // sharper than a 5 mm radius: a lid's corner or a fold, not an eyeball (12 mm) or cornea (8 mm)
  double eye_cell_m = 0.0005;
  // The eye's landmark below the height field's cell and the mesh's vertices: the apex of the
  // paraboloid fitted about the dome's top (as nose_apex_sigma_m; 0: the top itself). On the
  // same twice-reconstructed foreign recordings: the two scans' eyes 0.61 -> 0.20 mm apart on
  // average (p90 1.13 -> 0.32 mm); their mean errors 0.92 / 0.96 -> 0.77 / 0.82 mm.
  double eye_apex_sigma_m = 0.002;
  double eye_min_lateral_m = 0.018;  // from the mid-sagittal plane through the nose tip (half the least IPD, 26 mm, less the fit's tilt)
  // Non-rigid stage (issue 14): after the statistical fit, the model instance (surface points
  // and landmarks) is registered to the scan by non-rigid ICP (nonrigid_icp.h), which the
  // model's span cannot veto; the landmarks move with their neighbourhood, and projection and
  // refinement start from there. Off: the statistical fit's landmarks, as before.
  bool nonrigid = true;
  NonrigidParams nonrigid_params{};
  // Anchors (issue 14): after the levels, the nose tip and the chin found on the scan's geometry
  // (as refined below) become point-to-point targets of the model's nose and chin rows, each
  // weighing anchor_weight surface points, and the fit runs anchor_levels more.
  bool anchor_nose_and_chin = true;
  double anchor_weight = 50.0;
  std::vector<FitLevel> anchor_levels{{800, 6, 4}, {0, 1000, 3}};
};

struct ShapeFit {
  Similarity T_target_model;              // x_target = s R x_model + t
  Eigen::VectorXd b;                      // K (modes beyond the last level are 0)
  double rms_m = 0.0;                     // rms distance of the closest trim_keep share of the final inlier pairs
  double inlier_share = 0.0;              // model surface points with a non-boundary pair < inlier_distance
  std::int32_t iterations = 0;
  FaceLandmarks on_model;                 // the fitted model's landmarks, target frame
  FaceLandmarks on_registered;            // after the non-rigid stage (= on_model without it)
  bool nonrigid = false;                  // the non-rigid stage ran
  double nonrigid_rms_m = 0.0, nonrigid_inlier_share = 0.0;
  FaceLandmarks on_target;                // eyes: the closest target point; nose and chin refined (see FitParams)
  std::array<double, 4> projection_distance_m{};  // on_model to the closest target point
  std::array<bool, 4> projected{};        // false: farther than landmark_max_projection_m
  std::array<double, 4> refinement_m{};   // how far the refinement moved each landmark from its projection start
  // Whether each landmark was found on the scan's own geometry (eyes: a dome; nose: the
  // extremum; chin: the profile's pogonion) rather than only projected from the model.
  std::array<bool, 4> on_geometry{};
  std::array<double, 2> eye_dome_m{};     // the fall of the eyes' domes at eye_dome_scale_m (0: none)
  // Eyes found on the geometry: how far the scan's front-most surface halfway between them (the
  // nasal bridge) lies in front of them along the face's forward axis (0: none, or not found).
  double eye_bridge_m = 0.0;
  // How far the fitted shape lies outside the model's training population: the rms of the mode
  // coefficients in standard deviations, and how many sit at the +-max_b_sd limit (a face
  // outside the model's span drives many modes there; its model landmarks are then guesses).
  double shape_sd = 0.0;
  std::int32_t modes_at_limit = 0;
  // Per landmark in [0, 1]: share of the model points within confidence_radius_m that are
  // inliers x exp(-(local rms / 2 mm)^2 / 2) x exp(-(projection distance / 3 mm)^2 / 2).
  std::array<double, 4> confidence{};
};

// Pre: validate_shape_model(model) passed. target: a triangle mesh in metres, roughly in the
// model's frame orientation (+y up, +z out of the face within about +-25 deg pitch of a
// candidate and +-15 deg yaw), any position. Errors: kInvalidArgument (target without faces, bad
// params), kNumerical (fewer than 30 pairs in some iteration: the target is not a face or is
// far from the model). Allocates (a triangle grid and the topology of the target).
// Cost O(F) + sum over iterations of points x local triangles. Deterministic. Thread-safe.
Result<ShapeFit> fit_shape_model(const ShapeModel& model, const TriMesh& target, const FitParams& params = {});

// As fit_shape_model, but every fitted start's ShapeFit (FitParams::starts initial poses, those
// whose levels ran through), in decreasing order of their inlier shares: the first is
// fit_shape_model's. Each start after the first costs the landmark stage (non-rigid
// registration, refinement) once more, 100-250 ms on the x86 host; with `stop`, the list ends
// at the first start for which stop(fit) is true (nothing more is computed). For a choice among
// them by the trust rule: ssm::choose_start (fit_trust.h).
Result<std::vector<ShapeFit>> fit_shape_model_starts(const ShapeModel& model, const TriMesh& target,
                                                     const FitParams& params = {},
                                                     const std::function<bool(const ShapeFit&)>& stop = {});

}  // namespace fm::ssm
