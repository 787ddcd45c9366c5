// The rank-one update of a fixed-size normal-equation matrix, inline (Eigen only).
#pragma once

#include <Eigen/Core>

namespace fm {

// A += J J^T on the lower triangle (A(j, i) += J(i) J(j) for j >= i), element by element as
// Eigen's A.selfadjointView<Eigen::Lower>().rankUpdate(J) adds them, so the sums keep its every
// bit; Eigen's is a call per update into a loop of run-time length, and this is called per
// pixel or point in the pose fits. The strict upper triangle is not touched.
template <int N>
inline void add_outer_lower(Eigen::Matrix<double, N, N>& A, const Eigen::Matrix<double, N, 1>& J) noexcept {
  for (int col = 0; col < N; ++col) {
    for (int row = col; row < N; ++row) A(row, col) += J(col) * J(row);
  }
}

}  // namespace fm
