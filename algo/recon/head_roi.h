// A simple head region of interest: a STAND-IN until the head pose / segmentation stage exists
// (DESIGN.md data flow). The rule, on a depth map in metres (0 = invalid), camera frame:
//  1. nearest depth z_near: the first 1 cm histogram bin holding >= min_bin_pixels valid pixels
//     of the central region (central_fraction of width and height) -- robust to a few strays;
//  2. blob: every valid pixel with z < z_near + blob_depth_m (the person, not the room);
//  3. top of the head: the first image row holding >= min_row_pixels blob pixels;
//  4. the upper part: blob points less than upper_part_m below that row (camera y, at z_near);
//     its centroid, moved centre_offset_m further along +z (the visible surface is in front of
//     the head's centre), is the head centre;
//  5. ROI = the sphere of radius_m around that centre: head and upper neck, not the shoulders.
//  6. for tracking only, points more than track_below_centre_m below the centre (camera y) are
//     dropped too: the neck twists between head and shoulders (it is not rigid with the head)
//     and biases ICP towards too small a rotation (measured: 0.8x the true yaw with the neck).
// Assumes an upright head, nearest to the sensor, top of the head in the image (the device's
// protocol). Allocates nothing; deterministic; thread-safe.
#pragma once

#include <span>

#include "algo/recon/recon_types.h"

namespace fm::recon {

struct HeadRoiParams {
  float central_fraction = 0.5f;
  int min_bin_pixels = 50;
  float blob_depth_m = 0.25f;
  int min_row_pixels = 5;
  float upper_part_m = 0.20f;
  float centre_offset_m = 0.06f;
  float radius_m = 0.17f;
  float track_below_centre_m = 0.07f;
  int min_pixels = 1000;  // fewer blob pixels in the upper part: no head found
};

struct HeadRoi {
  bool found = false;
  Vec3f centre_cam = Vec3f::Zero();  // metres, camera frame
  float radius_m = 0;
  float nearest_m = 0;               // z_near
  int pixels = 0;                    // blob pixels of the upper part
};

// Pre: depth_m.size() == li.width * li.height.
HeadRoi find_head_roi(std::span<const float> depth_m, const LevelIntrinsics& li, const HeadRoiParams& p) noexcept;

}  // namespace fm::recon
