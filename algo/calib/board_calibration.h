// The depth camera's focal lengths from a board with holes (issue 16, docs/sensor_errors.md).
//
// A real unit's focal lengths differ from the declared ones (the Kinect v1 defaults, or a
// recording's) by about 1 %, and that is the one systematic error of the sensor that moves the
// millimetre measurements (docs/sensor_errors.md). The target: a flat board with a rectangular
// grid of round holes at a measured spacing S, held still in front of the sensor, nearer than
// anything else and at least 30 cm in front of what is behind it. The depth of the board is
// measured (the sensor's own depth scale is taken as true); its lateral scale is not: a point
// back-projected with the declared fx lands at x' = x f_true / f_declared.
//
// Method (calibrate_from_board):
//  1. the board's plane: the nearest surface holding a large share of the valid pixels (a depth
//     histogram), then a least-squares plane refitted on its inliers;
//  2. the holes: connected regions of pixels that are not on the plane (farther, or no data)
//     enclosed by the board (not touching the image border), of about a hole's expected area;
//     each hole's centre is the centroid of its pixels (the sensor fattens or thins an edge
//     the same all round a hole, so the centroid stays), carried onto the plane along its ray;
//  3. the grid: the holes' in-plane positions rounded to lattice indices (the grid's own
//     rotation taken from the nearest-neighbour directions);
//  4. the scales: for every pair of holes (i, j) the back-projected difference d' = (dx', dy',
//     dz) must have the true length L = S |(di, dj)| once undone, (dx'/sx)^2 + (dy'/sy)^2 +
//     dz^2 = L^2: linear in 1/sx^2 and 1/sy^2, solved by least squares over all pairs (each
//     row divided by L, so that each pair weighs by its length's noise). fx_true = sx fx, fy
//     likewise; their standard errors by the jackknife over holes (pairs share holes, so the
//     least squares' own errors would be too small).
// The principal point is kept (a board facing the sensor does not tell it) and so is the depth
// scale. Pure computation; allocates (a one-off command, not per frame).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "algo/core/camera.h"
#include "algo/core/result.h"

namespace fm::calib {

struct BoardTarget {
  int columns = 5, rows = 4;       // holes
  double spacing_m = 0.100;        // centre to centre, measured on the board
  double hole_diameter_m = 0.050;
};

struct BoardCalibrationParams {
  double min_board_share = 0.10;   // of the valid pixels: the board's plane must hold at least this
  double plane_band_m = 0.006;     // a pixel within this of the plane (or 3 plane rms) is board
  double min_hole_area = 0.4, max_hole_area = 2.0;  // x a hole's expected area in pixels
  int min_holes = 6;               // in at least two rows and two columns
};

struct BoardHole {
  double u = 0.0, v = 0.0;         // centroid, pixels
  int pixels = 0;
  Vec3 centre_cam{};               // on the plane, declared intrinsics (metres)
  int column = 0, row = 0;         // lattice indices (relative: the first hole found is not (0, 0))
};

struct BoardCalibration {
  Intrinsics declared, calibrated;           // calibrated: fx, fy scaled; cx, cy, size kept
  double scale_x = 1.0, scale_y = 1.0;       // f_true / f_declared
  double scale_x_se = 0.0, scale_y_se = 0.0; // jackknife over holes
  int holes_expected = 0, holes_found = 0, pairs = 0;
  double board_distance_m = 0.0;             // along the optical axis, at the holes' centroid
  double board_tilt_deg = 0.0;               // the plane's normal against the optical axis
  double plane_rms_m = 0.0;                  // the board's depth about its plane (noise + distortion)
  int board_pixels = 0;
  double spacing_rms_declared_m = 0.0;       // the pairs' length error, declared intrinsics ...
  double spacing_rms_calibrated_m = 0.0;     // ... and calibrated ones
  std::vector<BoardHole> holes;
};

// Per-pixel mean depth over frames (metres, 0 = no data): a pixel counts where at least
// min_share of the frames gave it data. Pre for add(): depth.size() == width * height.
class DepthAverage {
 public:
  DepthAverage(int width, int height);
  void add(std::span<const std::uint16_t> frame, DepthEncoding encoding);
  int frames() const noexcept { return frames_; }
  std::vector<float> mean(double min_share = 0.5) const;

 private:
  int width_, height_, frames_ = 0;
  std::vector<double> sum_;
  std::vector<std::int32_t> count_;
};

// depth: width x height of `declared`, metres, 0 = no data. Errors: kNotFound (no board, too
// few holes, no grid), kNumerical (a degenerate fit), kInvalidArgument (sizes, target).
Result<BoardCalibration> calibrate_from_board(std::span<const float> depth, const Intrinsics& declared,
                                              const BoardTarget& target, const BoardCalibrationParams& params = {});

}  // namespace fm::calib
