// Foreign heads (issue 14, point 1): a second head generator, written independently of
// sim/head_generator and never used to train a model (data/ssm, data/pose), so that the
// landmarks and the measurements can be tested on faces the models have never seen, the way a
// real person is foreign to them.
//
// What differs from head_generator, on purpose:
//  - construction: the skin is the zero set of a field sculpted from primitives (a
//    superellipsoid cranium, swept round-cone chains for the nose, the lips, the jaw and the
//    brow, ellipsoids for the cheekbones, the chin and the ears, a forward-leaning neck tube, a
//    superellipsoid torso), not Gaussian reliefs on ellipsoids;
//  - eyes OPEN: an eyeball (sphere plus corneal cap) behind eyelids with an almond-shaped
//    opening (canthal tilt, epicanthic folds), in an orbit that can be deep-set or prominent;
//  - anatomy outside our generator's span: hooked, snub and broad noses, receding and prominent
//    chins, left-right asymmetry, hollow cheeks on thin faces, an IPD range of 52-76 mm, and a
//    random smooth non-rigid warp of the whole face (several millimetres);
//  - topology: a lattice mesh (sim/implicit_mesher.h) at a cell size chosen per head, so no two
//    heads share a vertex order or a density;
//  - what the sensor sees beyond the skin: glasses frames (a worn object, rendered, not part
//    of the true head) and beards (faces the Kinect sees as hair: depth lost in patches).
//
// Landmarks, by the definitions of DESIGN.md on the exact surface (not the mesh): each eye is
// the surface point straight in front (+z) of its eyeball centre -- with the eyes open that is
// the cornea, the eyeball's visible surface in the eye opening --; the nose tip the most
// anterior (+z) point of the nose; the chin the most anterior point of the mid-sagittal profile
// (x = 0) below the mentolabial groove. Frame: metres, +y up, +z out of the face, +x the
// subject's left, origin near the head centre.
#pragma once

#include <cstdint>
#include <vector>

#include "algo/core/types.h"
#include "algo/mesh/tri_mesh.h"

namespace fm::sim {

enum class NoseShape : std::uint8_t { kStraight, kHooked, kSnub, kBroad };
enum class ChinShape : std::uint8_t { kAverage, kReceding, kProminent };
enum class EyeSet : std::uint8_t { kAverage, kDeepSet, kProminent };
enum class Beard : std::uint8_t { kNone, kFull, kGoatee };

// Everything drawn from the seed (std::mt19937 raw outputs, the same on every platform).
struct ForeignIdentity {
  bool male = false;
  double ipd_m = 0.063;
  NoseShape nose = NoseShape::kStraight;
  ChinShape chin = ChinShape::kAverage;
  EyeSet eyes = EyeSet::kAverage;
  bool epicanthic_fold = false;
  Beard beard = Beard::kNone;
  bool glasses = false;
  // Continuous factors (1 = the mean) and offsets (metres).
  double stature = 1.0, face_height = 1.0, face_width = 1.0, head_length = 1.0, jaw_width = 1.0;
  double nose_length = 1.0, nose_projection = 1.0, nose_width = 1.0;
  double chin_projection_m = 0.0, chin_height = 1.0, lip_fullness = 1.0, mouth_width = 1.0;
  double cheekbones = 1.0, brow = 1.0, eye_depth_m = 0.0, eye_opening_m = 0.010, canthal_tilt_rad = 0.0;
  double neck_thickness = 1.0, neck_tilt_rad = 0.2, ear_size = 1.0;
  // Asymmetry: left eye higher by (m), nose tip and chin shifted to the subject's left by (m),
  // left cheek fuller by (relative).
  double eye_height_diff_m = 0.0, nose_shift_m = 0.0, chin_shift_m = 0.0, cheek_diff = 0.0;
  double warp_amplitude_m = 0.0;  // sd of each component of each of the warp's bumps
};

ForeignIdentity draw_foreign_identity(std::uint32_t seed, bool male);

struct ForeignHeadParams {
  std::uint32_t seed = 0;     // identity, features, accessories, warp
  bool male = false;
  double fat = 0.5;           // 0 (hollow cheeks, thin neck) .. 1 (double chin, jowls, thick neck)
  double size = 1.0;          // overall scale on top of the identity's stature, 0.8..1.2
  double cell_m = 0.0;        // lattice cell (mean edge ~0.6 of it); 0 = drawn from the seed in 1.8..3.0 mm
  bool accessories = true;    // glasses and beards as drawn; false: neither
  bool warp = true;           // the non-rigid warp; false: none
};

struct ForeignHead {
  TriMesh mesh;                      // the skin: one component, one boundary loop (the cut below the shoulders)
  FaceLandmarks landmarks;           // on the exact skin (within a chord error of the mesh)
  ForeignIdentity identity;
  double cell_m = 0.0;
  TriMesh glasses;                   // worn, rigid with the head, head frame; empty without
  std::vector<std::uint8_t> beard_face;  // per mesh face: 1 = beard (the sensor sees it as hair)
  Vec3 left_eyeball_centre = Vec3::Zero(), right_eyeball_centre = Vec3::Zero();
};

// Deterministic (same params, same bytes); allocates; a few seconds (the field is evaluated
// some millions of times). Pre: 0 <= fat <= 1, 0.8 <= size <= 1.2, cell_m == 0 or
// 0.0008 <= cell_m <= 0.004 (FM_ASSERT).
ForeignHead generate_foreign_head(const ForeignHeadParams& params);

}  // namespace fm::sim
