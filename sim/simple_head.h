// A simple procedural head (skull, face with nose, eye sockets, lips and chin, neck) as a clean
// face mesh with its four landmarks: enough for demos, benchmarks and feature tests until the
// anatomical generator exists. Not a statistical model of anyone.
//
// Frame (DESIGN.md "File formats elsewhere"): metres, +y up, +z out of the face (the subject
// looks along +z), origin near the head centre, right-handed, so +x is the SUBJECT'S LEFT
// (a viewer facing the subject sees it on the viewer's right). FaceLandmarks::left_eye has x > 0.
#pragma once

#include "algo/core/types.h"
#include "algo/mesh/tri_mesh.h"

namespace fm::sim {

struct SimpleHeadParams {
  double scale = 1.0;  // uniform scale about the origin; 1 gives an interpupillary distance of 63 mm
  // Rings of vertices from the crown (one vertex) to the neck cut. They are spaced evenly along
  // the front midline between the forehead and the throat, twice as far apart on the crown and
  // the lower neck. 280 gives about 1.35 mm between rings on the face.
  int rings = 280;
  // Vertices on the longest ring. Spacing along a ring is even on the face and 2.2x wider on the
  // back of the head. 310 gives about 1.3 mm on the face, about 61 500 vertices in all.
  int segments = 310;
  // 0..1: soft tissue, at fat = 1 about 8 mm on the neck, 12 mm under the chin, 8 mm on the
  // jowls and 7 mm on the cheeks, and almost none on nose, eyes and lips (the nose tip moves
  // by far less than 1 mm), so that the face measurements grow with fat.
  double fat = 0.0;
};

struct SimpleHead {
  TriMesh mesh;
  FaceLandmarks landmarks;  // on the mesh surface (exactly, up to rounding)
};

// Builds the head. Surface: rounded skull, lower face and jaw, nose, shallow eye sockets with
// closed lids, brows, cheekbones, lips, chin, and a neck of radius about 5.8 cm cut by the plane
// y = -0.215 m x scale (0.235 m x scale below the eye line at y = +0.02 m x scale).
// Mesh: one connected manifold component, faces counter-clockwise seen from outside, exactly one
// boundary loop (the neck cut), no duplicates, no degenerate faces. With the defaults: smallest
// angle 21.8 degrees, 61 495 vertices, 122 854 faces, mean edge 1.38 mm on the
// face; the neck cut is 3.3 x D_eye from the nose tip and 2.4 x D_eye from the chin, so the
// paper's spheres (up to 1.65 x D_eye) stay clear of it.
// Landmarks: eyes = the closed eyelid straight in front (+z) of each eye centre (x = +-31.5 mm at
// scale 1); nose tip = the most anterior point of the head, which is also a mesh vertex; chin =
// the most anterior point of the chin (pogonion), 94 mm below the eye line at scale 1 as on an
// adult face (the mouth lies between it and the nose).
// Pre: scale > 0, rings >= 16, segments >= 16, 0 <= fat <= 1 (else FM_ASSERT).
// Deterministic; allocates; thread-safe; costs O(rings x segments) field evaluations plus a
// pass over all faces per landmark (about 0.3 s optimised, 2 s in a sanitised debug build).
SimpleHead make_simple_head(const SimpleHeadParams& p = {});

}  // namespace fm::sim
