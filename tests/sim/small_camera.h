// The simulated Kinect at a quarter of its resolution (160 x 120, the same field of view): the
// session tests need whole turns, not detail.
#pragma once

#include "sim/kinect_simulator.h"

namespace fm::sim::testing {

inline KinectParams small_camera(NoiseModel noise) {
  KinectParams k;
  k.noise = noise;
  k.intrinsics.fx = k.intrinsics.fy = 575.816 / 4.0;
  k.intrinsics.cx = 80.0;
  k.intrinsics.cy = 60.0;
  k.intrinsics.width = 160;
  k.intrinsics.height = 120;
  return k;
}

}  // namespace fm::sim::testing
