// Private helper: a tiny dense linear solve shared by the core's sources.
#pragma once

#include <cmath>
#include <utility>

namespace motionrecon::internal {

// Solves the n x n system g x = r (n <= 4) by Gaussian elimination with
// partial pivoting, in place. A pivot below 1e-300 in magnitude leaves that
// unknown at 0 (the caller's systems are positive semi-definite Gram
// matrices, where that is the least-squares choice).
inline void SolveSmall(double g[4][4], double r[4], int n, double x[4]) {
  for (int col = 0; col < n; ++col) {
    int piv = col;
    for (int row = col + 1; row < n; ++row) {
      if (std::abs(g[row][col]) > std::abs(g[piv][col])) piv = row;
    }
    std::swap(g[col], g[piv]);
    std::swap(r[col], r[piv]);
    if (std::abs(g[col][col]) < 1e-300) continue;
    for (int row = col + 1; row < n; ++row) {
      const double f = g[row][col] / g[col][col];
      for (int k = col; k < n; ++k) g[row][k] -= f * g[col][k];
      r[row] -= f * r[col];
    }
  }
  for (int row = n - 1; row >= 0; --row) {
    double v = r[row];
    for (int k = row + 1; k < n; ++k) v -= g[row][k] * x[k];
    x[row] = std::abs(g[row][row]) < 1e-300 ? 0.0 : v / g[row][row];
  }
}

}  // namespace motionrecon::internal
