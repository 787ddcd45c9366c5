// The calibration board of `facemorph calibrate` (issue 16) as the simulated Kinect sees it: a
// flat plate with a grid of round holes (calib::BoardTarget) held still in front of a wall,
// turned a little so that it does not face the sensor squarely. Deterministic; allocates at
// construction only.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "algo/calib/board_calibration.h"
#include "algo/mesh/tri_mesh.h"
#include "sim/kinect_simulator.h"

namespace fm::sim {

// The plate in its own frame: z = 0, x along the columns, y along the rows, centred on the grid;
// each hole a `segments`-gon (a multiple of 8) inside its square cell, the plate reaching
// margin_m beyond the outer cells. Both windings (seen from either side).
TriMesh make_hole_board(const calib::BoardTarget& target, double margin_m = 0.05, int segments = 48);

struct BoardPose {
  double distance_m = 0.9;                 // sensor to the board's centre, along the optical axis
  double yaw_deg = 12.0, pitch_deg = -8.0, roll_deg = 4.0;  // turned about its centre
  double wall_behind_m = 0.6;              // a wall this far behind the board's centre
};

class BoardScene {
 public:
  BoardScene(const calib::BoardTarget& target, const BoardPose& pose, double margin_m = 0.05);
  void render(KinectSimulator& kinect, std::uint64_t frame_seed, std::span<std::uint16_t> raw) const;
  // The holes' true centres in the camera frame (metres), row by row.
  const std::vector<Vec3>& hole_centres_cam() const noexcept { return holes_cam_; }

 private:
  TriMesh board_;
  std::vector<Vec3> board_cam_, wall_cam_, holes_cam_;
  std::vector<Face> wall_faces_;
};

}  // namespace fm::sim
