// An anatomical procedural head: skull, face, ears, neck and the top of the shoulders as one
// clean mesh of FIXED topology, with its four ground-truth landmarks (issue 4, "Synthetic world").
//
// Every generated head has the same vertex count and the same faces array, and vertex i is the
// same anatomical point on every head (the same fraction of arc length along the same meridian
// from the crown), so that a statistical shape model can be built from generated heads.
// The identity seed drives the face shape, `sex` the size and proportions, `fat` the soft
// tissue of the face periphery and the neck (the pattern of the paper's Figure 5: cheeks,
// jowls, under the chin, jaw line and neck grow; nose, eyes and mouth hardly move).
//
// Frame (DESIGN.md "File formats elsewhere"): metres, +y up, +z out of the face, +x = the
// subject's left, origin near the head centre (the eye line is about 2 cm above it).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "algo/core/types.h"
#include "algo/mesh/tri_mesh.h"
#include "sim/labels.h"

namespace fm::sim {

enum class Sex : std::uint8_t { kFemale, kMale };

struct HeadParams {
  Sex sex = Sex::kFemale;
  std::uint32_t identity_seed = 0;  // face-shape variation between people (std::mt19937)
  double fat = 0.0;                 // adiposity 0..1
  double size = 1.0;                // overall scale, 0.8..1.2; the eye spacing stays the identity's
};

struct GeneratedHead {
  TriMesh mesh;
  FaceLandmarks landmarks;  // on the smooth skin, within 0.1 mm of the mesh (the nose tip is a vertex)
};

// The identity's face-shape factors (1 = population mean of its sex) and interpupillary
// distance, as drawn from the seed. Exposed so that tests and studies can see what varied.
struct HeadIdentity {
  double ipd_m = 0.0;  // 52..76 mm: female N(61.7, 4.2), male N(64, 4.2) mm, clipped
  double nose_length = 1.0, nose_projection = 1.0, nose_width = 1.0;
  double chin_projection = 1.0, chin_height = 1.0;
  double jaw_width = 1.0, cheek_fullness = 1.0, brow_ridge = 1.0;
  double face_height = 1.0, face_width = 1.0, head_length = 1.0;
  double stature = 1.0;  // individual size variation on top of the sex's mean size
  // Issue 14 (wider identity variation): depth of the eye sockets and prominence of the closed
  // eyelids (deep-set to prominent eyes), and left-right asymmetry: the left eye higher by
  // eye_height_diff_m, the nose tip and the chin shifted to the subject's left by nose_shift_m
  // and chin_shift_m (a smooth displacement of the finished mesh; the landmarks move with it).
  double socket_depth = 1.0, eyeball_prominence = 1.0;
  double eye_height_diff_m = 0.0, nose_shift_m = 0.0, chin_shift_m = 0.0;
  // Open eyes (issue 14; a depth sensor sees people with their eyes open): the eye opening, an
  // almond between the lids (a smooth recess eye_recess_m deep, eye_opening_m tall, its axis
  // tilted up laterally by canthal_tilt_rad), with the cornea bulging cornea_rise_m in it.
  double eye_opening_m = 0.0095, canthal_tilt_rad = 0.05, eye_recess_m = 0.002, cornea_rise_m = 0.002;
};

// Deterministic on every platform: raw 32-bit std::mt19937 outputs mapped to (0, 1) by
// (x + 0.5) / 2^32, normals by Box-Muller, each factor clipped to +-2.5 sd. The spreads were
// widened for issue 14 (the models built from this generator spanned too little of real
// anatomy): IPD sd 3.5 -> 4.2 mm (clip 55..70 -> 52..76 mm), nose length / projection / width
// sd 8 / 10 / 8 % -> 12 / 16 / 12 %, chin projection 15 -> 30 %, face height / width 4 / 3 % ->
// 6 / 4 %, jaw width 4 -> 5 %, cheeks 20 -> 25 %, brow 20 -> 35 %, plus the eye and asymmetry
// factors and the open eyes above (socket depth sd 10 %, eyelid prominence 15 %: at 25 / 35 % the
// IPD became hard to read from the surface, mean |IPD error| of the fit 2.2 mm). (Face width, jaw
// and cheeks were widened less: at 5 / 7 / 30 %
// the pose stage's face + neck mask missed more of the wider faces, segmentation recall down to
// 0.93 on one of five subjects.)
HeadIdentity draw_identity(Sex sex, std::uint32_t identity_seed);

// Builds the head. Mesh: one connected manifold component, faces counter-clockwise seen from
// outside, exactly one boundary loop (the horizontal cut through the chest and shoulders,
// about 17 cm below the chin), no duplicates, no degenerate faces; about 1.2-1.4 mm edges on
// the face, coarser on the back of the head and the shoulders. Landmarks: eye centres = the
// eye surface straight in front (+z) of each eyeball centre (with the eyes open: the cornea in
// the eye opening; the mean template keeps the eyes closed); nose tip = the most anterior
// point of the nose; chin = the most anterior point of the chin on the midline (pogonion).
// Pre: 0 <= fat <= 1, 0.5 <= size <= 1.5 (else FM_ASSERT).
// Deterministic (bit-identical vertices for equal params); allocates; thread-safe. The first
// call also builds the shared mesh template (about as expensive as one head).
GeneratedHead generate_head(const HeadParams& p);

// `steps` heads of one identity with fat = 0, 1/(steps-1), ..., 1. Pre: steps >= 2.
std::vector<GeneratedHead> fattening_series(const HeadParams& base, int steps = 10);

// The body region of every template vertex (vertex i of every generated head): kFace, kNeck,
// kHair or kTorso. Decided once on the mean template geometry (female, fat 0.5, unit size), so
// it moves with the vertices. With y_e = the eye line, y_c = the chin landmark's height and the
// azimuth phi = atan2(|x|, z) (0 = straight ahead, 90 deg = the ears, 180 deg = the back):
//  - kHair: above the hairline, which runs at y_e + 6.5 cm over the forehead (phi <= 35 deg),
//    down to y_e + 3 cm over the ears (75..105 deg) and to the nape at y_c + 1.5 cm behind
//    (phi >= 135 deg), linear in phi between;
//  - kNeck / kFace: below the hairline, a vertex is kFace above the jaw line and kNeck below
//    it; the jaw line runs under the chin at y_c - 1.2 cm (phi <= 30 deg), rises to the angle
//    of the jaw below the ear at y_c + 1 cm (90 deg) and meets the nape hairline at y_c + 1.5 cm
//    (135 deg): the ears and the skin behind them are kFace;
//  - kTorso: below the base of the neck, where the skin leaves the neck tube for the shoulders
//    (below y_c - 4 cm and more than 1.3 times the neck's radius from its axis), and everything
//    below y_c - 12 cm (the boundary loop at the bottom cut is kTorso).
// Each region is one connected piece of the mesh. Built with the template; thread-safe.
std::span<const PixelLabel> template_vertex_regions();

// Distance between the eye centres (D_eye of the paper).
double interpupillary_distance(const FaceLandmarks& lm);

}  // namespace fm::sim
