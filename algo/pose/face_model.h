// The generic face model of the pose and segmentation stages (issue 6): points with outward
// normals on the face and the front of the neck, in the head frame (metres, +y up, +z out of
// the face, +x the subject's left, origin near the head centre; DESIGN.md). Built from any
// point set of that region, in practice the mean of the committed face shape model
// (data/ssm/face_model.fmssm, 2760 points on a 4 mm grid, read by the tool that composes).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "algo/core/result.h"
#include "algo/core/types.h"
#include "algo/recon/recon_types.h"

namespace fm::pose {

using recon::Pose;
using recon::Vec3f;

enum class FaceRegion : std::uint8_t { kFace = 1, kNeck = 2 };  // values as sim::PixelLabel

struct FaceModel {
  std::vector<Vec3f> points;   // head frame, metres
  std::vector<Vec3f> normals;  // unit, outward
  std::vector<FaceRegion> region;
  float spacing_m = 0.004f;    // typical distance between neighbouring points
  std::size_t size() const noexcept { return points.size(); }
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
