// Shared helpers of the shape model suites: partial noisy scans cut from generated heads, a
// vertex-clustering remesher (another topology and resolution), and the committed model.
#pragma once

#include <cstdint>
#include <random>

#include <Eigen/Geometry>

#include "algo/mesh/tri_mesh.h"
#include "algo/ssm/shape_model.h"

namespace fm::ssm::test {

// Faces of `head` with their centroid within radius_m of the nose tip and a normal not facing
// backwards (z > min_normal_z): the face and front of the neck, as a reconstruction sees them.
TriMesh cut_face_region(const TriMesh& head, const FaceLandmarks& lm, double radius_m, double min_normal_z);

// Moves every vertex by N(0, sigma_m) per coordinate.
void add_noise(TriMesh& mesh, double sigma_m, std::mt19937& rng);

// Vertex clustering (Rossignac & Borrel 1993): one vertex per cube of cell_m (the mean of its
// vertices), faces remapped, degenerate and duplicate faces dropped.
TriMesh cluster_vertices(const TriMesh& mesh, double cell_m);

// A random rigid motion: pitch/yaw/roll uniform in +-max_deg (pitch range as given), shift in
// +-max_shift_m per axis.
Eigen::Isometry3d random_pose(std::mt19937& rng, double max_pitch_deg, double max_yaw_deg, double max_shift_m);

FaceLandmarks transformed(const FaceLandmarks& lm, const Eigen::Isometry3d& T);

}  // namespace fm::ssm::test
