// Z-buffer rasteriser for simulated depth images: triangle meshes in a camera frame -> per-pixel
// depth (metres along z), surface normal, object id and ground-truth label (sim/labels.h). Buffers are sized once at construction;
// clear() and draw() allocate nothing. Deterministic.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "algo/core/camera.h"
#include "algo/mesh/tri_mesh.h"
#include "sim/labels.h"

namespace fm::sim {

class DepthRenderer {
 public:
  static constexpr float kEmpty = 0.0f;  // depth of a pixel no surface covers

  DepthRenderer(int width, int height);

  void clear();
  // How a drawn mesh labels its pixels: face_labels[f] for face f when given (one per face),
  // else `label` for every face.
  struct Labels {
    std::span<const PixelLabel> face_labels{};
    PixelLabel label = PixelLabel::kBackground;
  };

  // Draws a mesh whose vertices, moved by `offset`, are in this camera's frame (x right, y down,
  // z forward). Triangles facing away from the camera or closer than near_m are skipped.
  void draw(const Intrinsics& intr, std::span<const Vec3> vertices, std::span<const Face> faces,
            std::int32_t object_id, const Vec3& offset = Vec3::Zero(), double near_m = 0.1);
  void draw(const Intrinsics& intr, std::span<const Vec3> vertices, std::span<const Face> faces,
            std::int32_t object_id, const Labels& labels, const Vec3& offset = Vec3::Zero(), double near_m = 0.1);

  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }
  float depth(int u, int v) const { return depth_[index(u, v)]; }
  const Eigen::Vector3f& normal(int u, int v) const { return normal_[index(u, v)]; }  // unit, camera frame
  std::int32_t object(int u, int v) const { return object_[index(u, v)]; }              // -1 where empty
  PixelLabel label(int u, int v) const { return label_[index(u, v)]; }                   // kBackground where empty
  std::span<const PixelLabel> labels() const noexcept { return label_; }                  // row-major, width*height

 private:
  std::size_t index(int u, int v) const { return static_cast<std::size_t>(v) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(u); }

  int width_, height_;
  std::vector<float> depth_;
  std::vector<Eigen::Vector3f> normal_;
  std::vector<std::int32_t> object_;
  std::vector<PixelLabel> label_;
};

}  // namespace fm::sim
