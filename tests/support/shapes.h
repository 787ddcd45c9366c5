// Analytic test meshes (STYLE G18): planes, spheres, cylinders and caps in metres, with
// near-equilateral triangles, counter-clockwise faces seen from outside (+z for planes) and
// no randomness unless asked for. They are the oracles of the mesh and feature tests, so every
// vertex lies exactly on the analytic surface (up to rounding) unless a comment says otherwise.
// All functions allocate the returned mesh, are deterministic and thread-safe.
#pragma once

#include "algo/mesh/tri_mesh.h"

namespace fm::test {

// Flat disk in z = 0 centred at the origin: concentric rings k = 0..K at radius k * radius / K
// with 6k vertices each (a hexagonal lattice bent into rings), K = round(radius / edge).
// The outer ring lies on the circle, so the mesh is the inscribed 6K-gon; one boundary loop.
// Pre: radius_m > 0, 0 < edge_m <= radius_m.
TriMesh make_plane_disk(double radius_m, double edge_m);

// Square [-h, h]^2 in z = 0, n = round(2h / edge) cells a side, each cell split into two
// triangles with alternating diagonals (no preferred direction). Pre: h > 0, edge > 0.
TriMesh make_plane_grid(double half_size_m, double edge_m);

// Geodesic polyhedron of frequency n: every icosahedron edge cut into n segments, the
// triangular lattice of each face projected onto the sphere. #V = 10 n^2 + 2, #F = 20 n^2,
// closed, mean edge about 1.2 R / n. Pre: radius_m > 0, 1 <= frequency <= 2000.
TriMesh make_geodesic_sphere(double radius_m, int frequency);

// Icosphere with `subdivisions` edge halvings: the geodesic sphere of frequency 2^s.
// Pre: 0 <= subdivisions <= 10.
TriMesh make_icosphere(double radius_m, int subdivisions);

// Geodesic sphere whose frequency gives a mean edge length close to target_edge_m
// (frequency-n subdivision, so any edge length is reachable, not only halvings).
// Pre: radius_m > 0, target_edge_m > 0.
TriMesh make_sphere_with_edge(double radius_m, double target_edge_m);

// Open cylinder of the given radius around the y axis, y in [-h/2, h/2]. Consecutive rings are
// offset by half a step so the triangles are near-equilateral. Two boundary loops, outward
// normals. Pre: radius, height, edge > 0.
TriMesh make_open_cylinder(double radius_m, double height_m, double edge_m);

// Part of the sphere of the given radius centred at the origin with polar angle from +z at most
// cap_angle_rad: a pole vertex at +z and rings of constant polar angle, vertices exactly on the
// sphere, one boundary loop (the ring at cap_angle). Pre: 0 < cap_angle_rad < pi, edge > 0.
TriMesh make_sphere_cap(double radius_m, double cap_angle_rad, double edge_m);

// Moves every vertex by a random vector with components uniform in [-a, a], projected onto the
// vertex's tangent plane (area-weighted normal), to turn a regular mesh into an irregular one.
// Planes stay planar; curved surfaces are left by O(a^2 / radius). Keep a below about 0.3 x the
// edge length or triangles may flip. Deterministic for a given seed on every platform (raw
// std::mt19937 output is scaled by hand, not through a library distribution).
void jitter_vertices(TriMesh& mesh, double amplitude_m, unsigned seed);

// Smallest interior angle of any face (radians): catches slivers.
double min_angle(const TriMesh& mesh);

}  // namespace fm::test
