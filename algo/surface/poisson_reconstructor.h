// Screened Poisson surface reconstruction on a regular grid [Kazhdan & Hoppe 2013, "Screened
// Poisson Surface Reconstruction", ACM ToG 32(3)], the regular-grid variant.
//
// Energy (continuous, metres): E(chi) = integral |grad chi - V|^2 + sum_k s_k chi(p_k)^2, where
// V = sum_k c_k a_k n_k K(x - p_k) is the splatted normal field (K trilinear, a_k the surface area
// per sample from the local sample density, c_k the caller's weight / mean weight) and
// s_k = alpha * c_k * a_k / h_finest the screening (alpha = screening_weight, dimensionless; the
// screening pulls chi to 0 at the samples, so chi goes from about -1/2 inside to +1/2 outside).
// Discretisation: chi at grid nodes, forward differences on grid edges, Neumann boundary, which
// gives (L + S / h) chi = h D^T V with L the 7-point graph Laplacian. Solver: cascadic
// Jacobi-preconditioned conjugate gradients, coarse to fine (`levels` nested grids, each solution
// prolonged as the initial guess of the next), accumulated in double, sequential (deterministic).
// Iso-value: the c-weighted mean of chi at the samples. Surface: marching tetrahedra (see
// marching_tetrahedra.h), faces counter-clockwise seen from outside (the side the normals face).
//
// Grid: cubic cells; the longest side of the bounding box (plus `padding` on each side) gets
// max_resolution cells, the other sides as many cells as they need (rounded up to a multiple of
// 2^(levels-1)), so the grid adapts to the box (a face scan at 128: about 89 x 129 x 73 nodes,
// 2.5 mm cells). With cell_m > 0 the cells are cell_m, fewer on a smaller box, and larger only
// if the box needs more than max_resolution of them: the surface's detail then does not depend
// on how much the scan covers (issue 14: the finest cell ran 2.12-2.45 mm with the box, and a
// 7 % coarser one moved a foreign face's eyes 12 mm). Memory: 5 floats per node and level,
// reserved by the constructor for the worst case (max_resolution + 1)^3 (128: about 49 MB of
// address space, 144 -- the scan's -- 70 MB; the right-hand side lives in r until
// the solve starts, so b needs no array of its own) plus about 100 bytes per point
// for max_points; only the nodes of the actual grid are touched, so the resident memory is what
// the largest grid so far used (a face at 128: about 19 MB; 23 before b shared r).
// Measured (x86-64 Release, one core): 80k head samples at 128 -> 0.24 s; 100k sphere samples on a
// full 129^3 grid -> 0.7 s. Unit tests use 48-96 cells.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "algo/core/result.h"
#include "algo/mesh/tri_mesh.h"
#include "algo/surface/marching_tetrahedra.h"
#include "algo/surface/point_grid.h"

namespace fm {

struct PoissonConfig {
  std::int32_t max_resolution = 128;  // cells along the longest padded side (multiple of 2^(levels-1))
  double cell_m = 0.0;                // > 0: the finest cell (at most max_resolution of them per side)
  std::int32_t levels = 4;            // nested grids of the cascadic solver (1..6)
  double padding = 0.08;              // fraction of the longest side added on every side
  double screening_weight = 4.0;      // alpha (SSPR's default 4)
  std::int32_t cg_iterations = 20;    // maximum CG iterations per level (128^3, 100k points: ~0.7 s)
  double cg_tolerance = 1e-3;         // stop when |r| <= tol |b| (Jacobi-preconditioned CG)
  double density_radius_cells = 2.0;  // radius of the sample-density count, in finest cells
  std::size_t max_points = 200000;    // preallocated per-point buffers
};

struct PoissonStats {
  std::int32_t nx = 0, ny = 0, nz = 0;  // finest grid nodes
  double cell_m = 0.0;                  // finest cell size (metres)
  Vec3 origin = Vec3::Zero();           // position of node (0, 0, 0)
  float iso = 0.0f;
  std::array<std::int32_t, 6> cg_iterations{};  // per level, finest first
  double relative_residual = 0.0;               // finest level, |r| / |b| at exit
};

class PoissonReconstructor {
 public:
  // Allocates every buffer. Pre: config values in the ranges stated above (FM_ASSERT).
  explicit PoissonReconstructor(const PoissonConfig& config);

  // Reconstructs a closed (where the grid allows) surface through the oriented points and writes
  // it into `out` (cleared; capacity reused). Points in metres, any frame; normals point out of
  // the surface (need not be unit length; zero normals are ignored); weights are optional
  // confidences (empty = all 1, else one non-negative value per point).
  // Errors: kInvalidArgument (sizes differ, fewer than 16 usable points, non-finite input).
  // Allocates: nothing when #points <= max_points and `out` and the density bucket grid have
  // enough capacity from an earlier call (same or smaller input: tested with a counting operator
  // new); otherwise the per-point buffers, the bucket grid or `out` grow. Cost: O(#nodes * iterations +
  // #points * (iterations + density neighbours)). Deterministic (bit-identical for equal input).
  // Not thread-safe (one reconstructor per thread).
  Result<PoissonStats> reconstruct(std::span<const Vec3> points, std::span<const Vec3> normals,
                                   std::span<const double> weights, TriMesh& out);

  // The finest implicit function of the last call (valid until the next call or release_grids()).
  ScalarGridView implicit_function() const;

  // Hands the grids' physical pages back to the system (madvise MADV_DONTNEED) while keeping
  // the allocation: the next reconstruct() refills them with no allocation, the kernel giving
  // zero pages on first touch. For a caller that holds the reconstructor between scans and has
  // other work after it (the scan's trim, fit and measurements: the grids are about 19 MB of
  // the scan's peak). The grid values are discarded. Linux; elsewhere a no-op.
  void release_grids() noexcept;

 private:
  struct Level {
    std::int32_t nx = 0, ny = 0, nz = 0;
    double h = 0.0;
    std::vector<float> x, r, p, q, diag;  // r holds the right-hand side b until the solve starts
    std::size_t nodes() const { return ix(nx) * ix(ny) * ix(nz); }
  };

  Status prepare_points(std::span<const Vec3> points, std::span<const Vec3> normals, std::span<const double> weights);
  void setup_grid();
  void bind_points(const Level& lv);
  void build_rhs(Level& lv);
  void build_diagonal(Level& lv);
  void apply(const Level& lv, const std::vector<float>& in, std::vector<float>& out) const;
  std::int32_t solve(Level& lv, double* relative_residual);
  static double cg_update(float alpha, Level& lv, double* rr);
  void prolong(const Level& coarse, Level& fine) const;
  float mean_at_samples(const Level& lv) const;

  PoissonConfig cfg_;
  std::vector<Level> levels_;       // finest first
  std::vector<Vec3> pos_, nrm_;     // usable samples (unit normals)
  std::vector<double> conf_, area_; // c_k and a_k
  std::vector<std::int32_t> base_;  // per sample: lowest corner node at the current level
  std::vector<Eigen::Vector3f> frac_;
  std::vector<float> screen_;       // s_k / h at the current level
  PointGrid density_grid_;
  MarchingTetrahedra extractor_;
  Vec3 origin_ = Vec3::Zero();
  float iso_ = 0.0f;
};

}  // namespace fm
