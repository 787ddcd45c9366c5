#include "sim/calibration_board.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

#include "algo/core/assert.h"

namespace fm::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

void add_quad(TriMesh& m, const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const auto base = static_cast<VertexId>(m.vertices.size());
  for (const Vec3& p : {a, b, c, d}) m.vertices.push_back(p);
  m.faces.push_back(Face{base, static_cast<VertexId>(base + 1), static_cast<VertexId>(base + 2)});
  m.faces.push_back(Face{base, static_cast<VertexId>(base + 2), static_cast<VertexId>(base + 3)});
  m.faces.push_back(Face{base, static_cast<VertexId>(base + 2), static_cast<VertexId>(base + 1)});
  m.faces.push_back(Face{base, static_cast<VertexId>(base + 3), static_cast<VertexId>(base + 2)});
}

// Hole (row, col)'s centre in the board's frame: the grid centred on the origin.
Vec3 hole_centre(const calib::BoardTarget& t, int row, int col) {
  const double x0 = -0.5 * t.spacing_m * (t.columns - 1), y0 = -0.5 * t.spacing_m * (t.rows - 1);
  return {x0 + col * t.spacing_m, y0 + row * t.spacing_m, 0.0};
}

}  // namespace

TriMesh make_hole_board(const calib::BoardTarget& t, double margin_m, int segments) {
  FM_ASSERT(segments >= 8 && segments % 8 == 0, "make_hole_board: segments must be a multiple of 8");
  FM_ASSERT(t.columns >= 1 && t.rows >= 1 && t.hole_diameter_m < t.spacing_m, "make_hole_board: bad target");
  TriMesh m;
  const double s = t.spacing_m, r = 0.5 * t.hole_diameter_m;
  for (int row = 0; row < t.rows; ++row) {
    for (int col = 0; col < t.columns; ++col) {
      const Vec3 c = hole_centre(t, row, col);
      // Ring between the hole's polygon and the cell's square, sampled at the same angles (the
      // square's corners fall on samples since segments is a multiple of 8).
      for (int k = 0; k < segments; ++k) {
        const double a0 = 2.0 * std::numbers::pi * k / segments, a1 = 2.0 * std::numbers::pi * (k + 1) / segments;
        const auto square = [&](double a) {
          const double cs = std::cos(a), sn = std::sin(a);
          return Vec3(c + 0.5 * s / std::max(std::abs(cs), std::abs(sn)) * Vec3(cs, sn, 0.0));
        };
        add_quad(m, c + r * Vec3(std::cos(a0), std::sin(a0), 0.0), square(a0), square(a1), c + r * Vec3(std::cos(a1), std::sin(a1), 0.0));
      }
    }
  }
  if (margin_m > 0.0) {  // the frame around the cells
    const double hx = 0.5 * s * t.columns, hy = 0.5 * s * t.rows, ox = hx + margin_m, oy = hy + margin_m;
    add_quad(m, Vec3(-ox, -oy, 0), Vec3(ox, -oy, 0), Vec3(ox, -hy, 0), Vec3(-ox, -hy, 0));
    add_quad(m, Vec3(-ox, hy, 0), Vec3(ox, hy, 0), Vec3(ox, oy, 0), Vec3(-ox, oy, 0));
    add_quad(m, Vec3(-ox, -hy, 0), Vec3(-hx, -hy, 0), Vec3(-hx, hy, 0), Vec3(-ox, hy, 0));
    add_quad(m, Vec3(hx, -hy, 0), Vec3(ox, -hy, 0), Vec3(ox, hy, 0), Vec3(hx, hy, 0));
  }
  return m;
}

BoardScene::BoardScene(const calib::BoardTarget& t, const BoardPose& pose, double margin_m) : board_(make_hole_board(t, margin_m)) {
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(pose.yaw_deg * kDeg, Vec3::UnitY()) *
                             Eigen::AngleAxisd(pose.pitch_deg * kDeg, Vec3::UnitX()) *
                             Eigen::AngleAxisd(pose.roll_deg * kDeg, Vec3::UnitZ()))
                                .toRotationMatrix();
  const Vec3 centre(0.0, 0.0, pose.distance_m);
  for (const Vec3& p : board_.vertices) board_cam_.push_back(R * p + centre);
  for (int row = 0; row < t.rows; ++row) {
    for (int col = 0; col < t.columns; ++col) holes_cam_.push_back(R * hole_centre(t, row, col) + centre);
  }
  const double z = pose.distance_m + pose.wall_behind_m, h = 2.0 * z;
  wall_cam_ = {Vec3(-h, -h, z), Vec3(h, -h, z), Vec3(h, h, z), Vec3(-h, h, z)};
  wall_faces_ = {Face{0, 1, 2}, Face{0, 2, 3}, Face{0, 2, 1}, Face{0, 3, 2}};
}

void BoardScene::render(KinectSimulator& kinect, std::uint64_t frame_seed, std::span<std::uint16_t> raw) const {
  const std::array<SceneMesh, 2> scene{SceneMesh{board_cam_, board_.faces}, SceneMesh{wall_cam_, wall_faces_}};
  kinect.render(scene, frame_seed, raw);
}

}  // namespace fm::sim
