// The paper's acquisition protocol, simulated: the sensor is fixed at 0.7-1.0 m, slightly below
// face height and tilted up so that the region under the chin is seen; the person turns the
// head slowly to the left, then to the right (default yaw +-40 deg over 5 s, 150 frames at
// 30 Hz) with a little pitch, roll and sway. The head turns about the neck; the shoulders stay
// still and the neck between them twists (linear blend of the two rigid motions).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "algo/mesh/tri_mesh.h"
#include "sim/kinect_simulator.h"

namespace fm::sim {

struct AcquisitionParams {
  int frames = 150;
  double fps = 30.0;
  double yaw_deg = 40.0;          // amplitude of the turn, each side
  double pitch_deg = 4.0;         // nodding amplitude
  double roll_deg = 2.0;
  double sway_m = 0.008;          // translation amplitude of the head
  double distance_m = 0.8;        // horizontal distance from the sensor to the nose tip
  double sensor_below_m = 0.15;   // sensor height below the nose tip; it is tilted up to the face
  bool wall = true;               // a wall 0.6 m behind the head
  std::uint64_t seed = 1;         // noise, and the small random phase of pitch/roll/sway
  double start_phase = 0.0;       // where in the left-right cycle the session starts (0..1): a start pose
};

// Poses of one session. World frame = head frame at rest (+y up, +z out of the face).
struct Trajectory {
  Eigen::Isometry3d T_cam_world;                 // fixed sensor
  std::vector<Eigen::Isometry3d> T_world_head;   // per frame
  std::vector<double> time_s;

  Eigen::Isometry3d T_cam_head(std::size_t frame) const { return T_cam_world * T_world_head[frame]; }
};

Trajectory make_trajectory(const AcquisitionParams& p, const FaceLandmarks& lm);

// Renders the frames of a session, reusing its buffers (no allocation after construction).
class SessionRenderer {
 public:
  // Borrows head (metres, head frame) for its lifetime.
  SessionRenderer(const TriMesh& head, const FaceLandmarks& lm, const AcquisitionParams& acq,
                  const KinectParams& kinect);

  const Trajectory& trajectory() const noexcept { return traj_; }
  int num_frames() const noexcept { return static_cast<int>(traj_.time_s.size()); }
  // Fills raw (width*height) with frame i.
  void render(int frame, std::span<std::uint16_t> raw);
  const KinectSimulator& simulator() const noexcept { return sim_; }

 private:
  void pose_head(int frame);

  const TriMesh& head_;
  AcquisitionParams acq_;
  Trajectory traj_;
  std::vector<double> weight_;     // per vertex: 1 moves with the head, 0 stays with the torso
  std::vector<Vec3> head_cam_;     // posed head, camera frame
  std::vector<Vec3> wall_cam_;
  std::vector<Face> wall_faces_;
  KinectSimulator sim_;
};

}  // namespace fm::sim
