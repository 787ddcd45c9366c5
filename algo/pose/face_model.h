// The generic face model of the pose and segmentation stages (issue 6): points with outward
// normals on the face and the neck, in the head frame (metres, +y up, +z out of the face, +x
// the subject's left, origin near the head centre; DESIGN.md), and optionally shape modes.
// The committed one (data/pose/head_model.fmhm) is `facemorph pose-model-build`'s mean of
// generator heads with their principal components; make_face_model() builds a rigid one from
// any point set of that region (the tools use it for the face shape model's mean).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "algo/core/result.h"
#include "algo/core/types.h"
#include "algo/recon/recon_types.h"

namespace fm::pose {

using recon::Pose;
using recon::Vec3f;

// kScalp: the front of the scalp above the hairline, in the mask only (the pose fit uses the face;
// the segmenter keeps the scalp's strip so that the measurements' spheres and disks, up to 1.65
// D_eye from the nose tip, stay on the scan on large heads: issue 14, point 6). Values as
// sim::PixelLabel (kHair = 3).
enum class FaceRegion : std::uint8_t { kFace = 1, kNeck = 2, kScalp = 3 };

// Shape modes: the fits estimate at most this many (the pose fit's normal equations are fixed-size).
inline constexpr int kMaxShapeModes = 12;

// Coefficients of the shape modes, in standard deviations of the population (b_k ~ N(0, 1)).
struct ShapeCoeffs {
  std::array<float, kMaxShapeModes> b{};
};

struct FaceModel {
  std::vector<Vec3f> points;   // head frame, metres: the mean shape
  std::vector<Vec3f> normals;  // unit, outward (of the mean shape)
  std::vector<FaceRegion> region;
  float spacing_m = 0.004f;    // typical distance between neighbouring points
  // Shape modes (principal components of the generator's heads, each scaled by its standard
  // deviation), mode k of point i at modes[k * size() + i]: a head of the population is
  // points[i] + sum_k b_k modes[k * size() + i]. num_modes = 0: a rigid model.
  int num_modes = 0;
  std::vector<Vec3f> modes;
  std::size_t size() const noexcept { return points.size(); }
  const Vec3f& mode(int k, std::size_t i) const noexcept { return modes[static_cast<std::size_t>(k) * size() + i]; }
  Vec3f shaped_point(std::size_t i, const ShapeCoeffs& c) const noexcept {
    Vec3f p = points[i];
    for (int k = 0; k < num_modes; ++k) p += c.b[static_cast<std::size_t>(k)] * mode(k, i);
    return p;
  }
};

struct FaceModelParams {
  float normal_radius_m = 0.010f;  // neighbours of the normal's local plane fit
  int min_neighbours = 5;          // fewer: the point is dropped (a stray)
  float spacing_m = 0.004f;        // the input's grid (the SSM's 4 mm cells)
  // Points lower than chin.y - neck_below_chin_m are neck, the rest face.
  float neck_below_chin_m = 0.005f;
};

// Normals by a local plane fit (PCA over the neighbours within normal_radius_m), oriented away
// from the head's vertical axis behind the face (x = 0, z = -0.02 m). regions: per point, or
// empty to split face / neck at the chin's height (neck_below_chin_m). Errors:
// kInvalidArgument (fewer than 100 points kept, regions of another size). Cost O(n^2)
// (n ~ 3000: a few ms, once). Allocates; deterministic.
Result<FaceModel> make_face_model(std::span<const Vec3> points_head, const Vec3& chin_head,
                                  std::span<const FaceRegion> regions = {}, const FaceModelParams& p = {});

}  // namespace fm::pose
