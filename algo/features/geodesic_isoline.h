// Lengths of iso-lines of a scalar field on the vertices of a triangle mesh, the field linear in
// each triangle: the boundaries of geodesic disks for Morpho_G (paper section 3.2).
#pragma once

#include <span>
#include <vector>

#include "algo/mesh/tri_mesh.h"

namespace fm {

// lengths[i] = length (metres) of the level set {field = levels[i]}. Vertices with an infinite
// value count as beyond every level. Pre: levels ascending; field.size() == #V.
// Cost O(F + crossings); allocates nothing.
void isoline_lengths(const TriMesh& mesh, const std::vector<double>& field, std::span<const double> levels,
                     std::span<double> lengths);

}  // namespace fm
