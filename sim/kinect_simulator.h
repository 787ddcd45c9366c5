// Kinect v1 depth simulator (DESIGN.md "Kinect v1 noise"): renders a scene of meshes in the
// camera frame and writes raw 11-bit disparity (kKinectNoData = no data), 640x480 by default.
//
// Per pixel, in this order:
//  1. lateral noise: the surface is sampled at the pixel moved by N(0, sigma_L) in u and v,
//     sigma_L = 0.8 + 0.034 theta / (pi/2 - theta) pixels, theta the angle to the normal;
//  2. projector shadow: no data where the IR projector (baseline_m to the camera's -x side)
//     does not see the surface point (shadow map rendered from the projector);
//  3. grazing angles: no data with a probability rising from 0 at grazing_start_deg to 1 at
//     grazing_full_deg;
//  4. flying pixels: at depth discontinuities (> flying_jump_m across the 3x3 neighbourhood)
//     a pixel takes, with probability flying_probability, a depth between the two surfaces;
//  5. axial noise and quantisation: z + N(0, s) rounded to the nearest raw disparity, with s
//     chosen so that the total (noise plus rounding, variance step^2/12) has the standard
//     deviation sigma_z(z) of Nguyen et al. (measured on real, quantised output).
//  6. hair (SurfaceMaterial::kHair, the hair cap of the room scene): the Kinect sees hair poorly;
//     a hair pixel is dropped in whole 4x4-pixel patches with probability hair_patch_dropout
//     and on its own with probability hair_pixel_dropout, and what remains gets extra axial
//     noise N(0, hair_sigma_m). Its random numbers come from their own stream, so scenes
//     without hair give the same bytes as before hair existed.
// Noise kNone keeps only the geometry and the quantisation (no shadows, dropouts, noise).
// The ideal (noiseless) render also yields the ground-truth label of every pixel (labels()).
// Seeded and deterministic; buffers are allocated once, render() allocates nothing.
#pragma once

#include <cstdint>
#include <span>

#include "algo/core/camera.h"
#include "sim/depth_renderer.h"

namespace fm::sim {

enum class NoiseModel : std::uint8_t { kNone, kKinect1 };

struct KinectParams {
  Intrinsics intrinsics;
  NoiseModel noise = NoiseModel::kKinect1;
  double baseline_m = 0.075;          // IR projector to IR camera
  double grazing_start_deg = 70.0;
  double grazing_full_deg = 85.0;
  double flying_jump_m = 0.03;
  double flying_probability = 0.3;
  double min_depth_m = 0.4, max_depth_m = 4.0;  // outside: no data
  double hair_patch_dropout = 0.35;   // per 4x4-pixel patch of hair, per frame
  double hair_pixel_dropout = 0.3;    // per remaining hair pixel
  double hair_sigma_m = 0.004;        // extra axial noise on hair
};

enum class SurfaceMaterial : std::uint8_t { kSkin, kHair };

// A mesh placed in the scene: vertices already in the camera frame.
struct SceneMesh {
  std::span<const Vec3> vertices_cam;
  std::span<const Face> faces;
  DepthRenderer::Labels labels{};  // ground truth of its pixels (default: kBackground)
  SurfaceMaterial material = SurfaceMaterial::kSkin;
};

class KinectSimulator {
 public:
  explicit KinectSimulator(const KinectParams& p);

  // Renders the scene and fills raw (width*height values, row-major). frame_seed selects the
  // noise; the same scene and seed give the same bytes.
  void render(std::span<const SceneMesh> scene, std::uint64_t frame_seed, std::span<std::uint16_t> raw);

  const KinectParams& params() const noexcept { return p_; }
  // The noiseless depth of the last render (metres, 0 = empty), for ground-truth labels.
  const DepthRenderer& ideal() const noexcept { return camera_; }
  // Ground-truth label per pixel of the last render (row-major, width*height), noiseless.
  std::span<const PixelLabel> labels() const noexcept { return camera_.labels(); }

 private:
  bool in_projector_shadow(const Vec3& p_cam) const;
  double flying_depth(int u, int v, double z, double mix) const;

  KinectParams p_;
  Intrinsics projector_intr_;
  DepthRenderer camera_, projector_;
};

}  // namespace fm::sim
