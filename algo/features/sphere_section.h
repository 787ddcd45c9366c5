// Where Euclidean spheres cut a triangle mesh (paper section 3.2, Morpho_E and Annuli).
// Both are exact on the polyhedral surface: in a triangle's plane a sphere is a circle, so the
// section is a set of circular arcs and the part of a triangle inside a ball is a
// triangle-disk intersection, computed in closed form (no sampling, no whole-triangle counting).
#pragma once

#include <span>

#include "algo/mesh/mesh_topology.h"

namespace fm {

// lengths[i] = total length (metres) of the curve where the sphere |x - center| = radii[i]
// meets the surface. Pre: radii ascending and positive, lengths.size() == radii.size().
// Cost O(F + crossings); allocates nothing.
void sphere_section_lengths(const TriMesh& mesh, const Vec3& center, std::span<const double> radii,
                            std::span<double> lengths);

// Area (m^2) of the surface inside the ball |x - center| < radius. Cost O(F).
double area_inside_ball(const TriMesh& mesh, const Vec3& center, double radius);

// Area (m^2) of the surface between the spheres of radii r_inner < r_outer around center.
double annulus_area(const TriMesh& mesh, const Vec3& center, double r_inner, double r_outer);

// Smallest Euclidean distance (metres) from p to the mesh boundary (its boundary edges as
// segments); +infinity on a closed mesh.
double distance_to_boundary(const TriMesh& mesh, const MeshTopology& topo, const Vec3& p);

// The same, over the part of the boundary in the half-space (x - p) . down_dir >= 0 only (the
// boundary edges clipped to it); down_dir need not be unit, and zero keeps the whole boundary.
// +infinity if none lies there.
double distance_to_boundary_in_half_space(const TriMesh& mesh, const MeshTopology& topo, const Vec3& p,
                                          const Vec3& down_dir);

// Per-triangle pieces, exposed for tests. Triangle (a, b, c), sphere (center, radius).
double triangle_sphere_arc_length(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& center, double radius);
double triangle_ball_area(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& center, double radius);

}  // namespace fm
