// Test scenes for the reconstruction suite (STYLE G18): analytic depth maps and simulated
// Kinect frames of a head, built in memory.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "algo/recon/reconstructor.h"
#include "sim/acquisition.h"
#include "sim/kinect_simulator.h"
#include "sim/simple_head.h"

namespace fm::recon::test {

// Exact depth (metres, 0 = no surface) of a fronto-parallel plane / a sphere, level-0 pixels.
std::vector<float> plane_depth(const LevelIntrinsics& li, float z_m);
std::vector<float> sphere_depth(const LevelIntrinsics& li, const Vec3f& centre_cam, float radius_m);
// Raw 11-bit frame of a fronto-parallel plane (quantised like the sensor, no noise).
std::vector<std::uint16_t> plane_raw(const Intrinsics& intr, double z_m);

// The simple head at a reduced mesh resolution (fast to build and render), built once.
const sim::SimpleHead& test_head();
// The head's pose at the first frame of the default acquisition (0.8 m, sensor below, tilted).
Eigen::Isometry3d first_T_cam_head();
// One Kinect frame of the head alone (no wall) at T_cam_head.
std::vector<std::uint16_t> render_head(const Eigen::Isometry3d& T_cam_head, sim::NoiseModel noise, std::uint64_t seed);

struct Session {
  std::vector<std::vector<std::uint16_t>> frames;
  std::vector<Eigen::Isometry3d> T_cam_head;  // ground truth per frame
};
Session render_session(const sim::AcquisitionParams& acq, sim::NoiseModel noise);

// Ground-truth T_world_cam of frame k with world = camera frame of frame 0 carried by the head.
Eigen::Isometry3d true_T_world_cam(const Session& s, std::size_t k);

// A small configuration for tests (qemu, ASan): 3 mm voxels, 0.33 m cube.
ReconstructorConfig small_config();

}  // namespace fm::recon::test
