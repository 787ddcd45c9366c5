// 8-bit preview images of what the simulator produces: a raw depth frame as grey levels (near =
// bright, no data = black) and a mesh rendered with Lambert shading from the front.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "algo/core/camera.h"
#include "algo/mesh/tri_mesh.h"

namespace fm::sim {

// Maps raw disparity in [near_m, far_m] to 255..32 grey; no data and out of range are 0.
std::vector<std::uint8_t> depth_preview(std::span<const std::uint16_t> raw, double near_m, double far_m);

// The mesh (head frame: +y up, +z towards the viewer) seen from distance_m in front, shaded by
// a light from the viewer's upper left. Returns width*height grey pixels.
std::vector<std::uint8_t> shaded_preview(const TriMesh& mesh, const Intrinsics& intr, double distance_m);

}  // namespace fm::sim
