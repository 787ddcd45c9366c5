#include "sim/preview.h"

#include <algorithm>
#include <cmath>

#include "sim/depth_renderer.h"

namespace fm::sim {

std::vector<std::uint8_t> depth_preview(std::span<const std::uint16_t> raw, double near_m, double far_m) {
  std::vector<std::uint8_t> out(raw.size(), 0);
  for (std::size_t i = 0; i < raw.size(); ++i) {
    const double z = kinect_raw_to_metres(raw[i]);
    if (z <= 0.0 || z < near_m || z > far_m) continue;
    const double t = (z - near_m) / (far_m - near_m);
    out[i] = static_cast<std::uint8_t>(std::lround(255.0 - 223.0 * t));
  }
  return out;
}

std::vector<std::uint8_t> shaded_preview(const TriMesh& mesh, const Intrinsics& intr, double distance_m) {
  // Head frame to camera frame: x stays, y and z flip (the camera looks at the face along -z).
  std::vector<Vec3> cam(mesh.num_vertices());
  for (std::size_t v = 0; v < cam.size(); ++v) {
    const Vec3& p = mesh.vertices[v];
    cam[v] = Vec3(p.x(), -p.y(), distance_m - p.z());
  }
  DepthRenderer r(intr.width, intr.height);
  r.draw(intr, cam, mesh.faces, 0);
  const Eigen::Vector3f light = Eigen::Vector3f(-0.4f, -0.5f, -1.0f).normalized();  // towards the light
  std::vector<std::uint8_t> out(static_cast<std::size_t>(intr.width) * static_cast<std::size_t>(intr.height), 0);
  for (int v = 0; v < intr.height; ++v) {
    for (int u = 0; u < intr.width; ++u) {
      if (r.depth(u, v) == DepthRenderer::kEmpty) continue;
      const float lambert = std::max(0.0f, r.normal(u, v).dot(light));
      out[static_cast<std::size_t>(v) * static_cast<std::size_t>(intr.width) + static_cast<std::size_t>(u)] =
          static_cast<std::uint8_t>(std::lround(40.0f + 215.0f * lambert));
    }
  }
  return out;
}

}  // namespace fm::sim
