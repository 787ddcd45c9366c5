#include "sim/depth_renderer.h"

#include <algorithm>
#include <cmath>

#include "algo/core/assert.h"

namespace fm::sim {

DepthRenderer::DepthRenderer(int width, int height)
    : width_(width),
      height_(height),
      depth_(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), kEmpty),
      normal_(depth_.size(), Eigen::Vector3f::Zero()),
      object_(depth_.size(), -1),
      label_(depth_.size(), PixelLabel::kBackground) {}

void DepthRenderer::clear() {
  std::fill(depth_.begin(), depth_.end(), kEmpty);
  std::fill(object_.begin(), object_.end(), -1);
  std::fill(label_.begin(), label_.end(), PixelLabel::kBackground);
}

void DepthRenderer::draw(const Intrinsics& intr, std::span<const Vec3> vertices, std::span<const Face> faces,
                         std::int32_t object_id, const Vec3& offset, double near_m) {
  draw(intr, vertices, faces, object_id, Labels{}, offset, near_m);
}

void DepthRenderer::draw(const Intrinsics& intr, std::span<const Vec3> vertices, std::span<const Face> faces,
                         std::int32_t object_id, const Labels& labels, const Vec3& offset, double near_m) {
  FM_ASSERT(labels.face_labels.empty() || labels.face_labels.size() == faces.size(),
            "DepthRenderer::draw: one label per face");
  for (std::size_t fi = 0; fi < faces.size(); ++fi) {
    const Face& f = faces[fi];
    const PixelLabel label = labels.face_labels.empty() ? labels.label : labels.face_labels[fi];
    const Vec3 a = vertices[ix(f[0])] + offset;
    const Vec3 b = vertices[ix(f[1])] + offset;
    const Vec3 c = vertices[ix(f[2])] + offset;
    if (a.z() < near_m || b.z() < near_m || c.z() < near_m) continue;
    const Vec3 n = (b - a).cross(c - a);
    if (n.dot(a) >= 0.0) continue;  // back face (or edge-on): the camera sees its inside
    const Vec2 pa = intr.project(a), pb = intr.project(b), pc = intr.project(c);
    const double area = (pb - pa).x() * (pc - pa).y() - (pb - pa).y() * (pc - pa).x();
    if (area == 0.0) continue;
    const int u0 = std::max(0, static_cast<int>(std::ceil(std::min({pa.x(), pb.x(), pc.x()}))));
    const int u1 = std::min(width_ - 1, static_cast<int>(std::floor(std::max({pa.x(), pb.x(), pc.x()}))));
    const int v0 = std::max(0, static_cast<int>(std::ceil(std::min({pa.y(), pb.y(), pc.y()}))));
    const int v1 = std::min(height_ - 1, static_cast<int>(std::floor(std::max({pa.y(), pb.y(), pc.y()}))));
    if (u0 > u1 || v0 > v1) continue;
    const Eigen::Vector3f normal = n.normalized().cast<float>();
    const double inv_area = 1.0 / area;
    const double iza = 1.0 / a.z(), izb = 1.0 / b.z(), izc = 1.0 / c.z();
    for (int v = v0; v <= v1; ++v) {
      for (int u = u0; u <= u1; ++u) {
        const double px = u, py = v;
        // Screen-space barycentric weights; inverse depth is affine in screen space.
        const double wa = ((pb.x() - px) * (pc.y() - py) - (pb.y() - py) * (pc.x() - px)) * inv_area;
        const double wb = ((pc.x() - px) * (pa.y() - py) - (pc.y() - py) * (pa.x() - px)) * inv_area;
        const double wc = 1.0 - wa - wb;
        if (wa < 0.0 || wb < 0.0 || wc < 0.0) continue;
        const auto z = static_cast<float>(1.0 / (wa * iza + wb * izb + wc * izc));
        const std::size_t i = index(u, v);
        if (depth_[i] != kEmpty && depth_[i] <= z) continue;
        depth_[i] = z;
        normal_[i] = normal;
        object_[i] = object_id;
        label_[i] = label;
      }
    }
  }
}

}  // namespace fm::sim
