// Private: operations on the control lattices of the multilevel B-spline
// (multilevel_bspline.h): the uniform cubic basis, the banded solve of a
// level's normal equations, sums over the samples, the polynomial a fit starts
// from, and exact refinement between a lattice and one of half its spacing.
//
// A lattice of n intervals over [start, start + n h] has n + 3 control points;
// lattices and sample values are row-major with the C channels innermost. A
// band matrix holds a symmetric matrix with three off-diagonals as
// band[j * 4 + d] = A(j, j + d), d = 0..3. The channel loops vectorise: their
// definitions carry MR_VECTOR_CLONES (simd.h), compiled for AVX2 + FMA as well
// as the baseline; a declaration must not (a caller's unit would emit a second
// dispatcher, for clones it does not have).
#pragma once

#include <cmath>
#include <cstddef>
#include <vector>

namespace motionrecon::internal {

// Uniform cubic B-spline basis at u in [0, 1] and its derivatives in u.
inline void Basis(double u, double b[4]) {
  constexpr double k6 = 1.0 / 6.0;
  const double v = 1.0 - u, u2 = u * u, u3 = u2 * u;
  b[0] = v * v * v * k6;
  b[1] = (3.0 * u3 - 6.0 * u2 + 4.0) * k6;
  b[2] = (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) * k6;
  b[3] = u3 * k6;
}
inline void Basis1(double u, double b[4]) {
  const double v = 1.0 - u;
  b[0] = -0.5 * v * v;
  b[1] = 1.5 * u * u - 2.0 * u;
  b[2] = -1.5 * u * u + u + 0.5;
  b[3] = 0.5 * u * u;
}
inline void Basis2(double u, double b[4]) {
  b[0] = 1.0 - u;
  b[1] = 3.0 * u - 2.0;
  b[2] = -3.0 * u + 1.0;
  b[3] = u;
}

// Interval index and local parameter of time t on a lattice of n intervals.
inline int Locate(double t, double start, double h, int n, double* u) {
  const double s = (t - start) / h;
  const double f = std::floor(s);
  // Clamped as a double: a time far outside (or a NaN) must not reach the int conversion.
  const int i = f >= n - 1 ? n - 1 : (f >= 0.0 ? static_cast<int>(f) : 0);
  *u = s - i;
  return i;
}

// Solves the symmetric positive definite banded system A x = b in place
// (A: m rows, band form; b: m x C row-major, column `channel` only when
// channel >= 0, all columns otherwise).
void BandCholeskySolve(const std::vector<double>& band, int m, double* b, int channels, int channel);

// Control points (n + 3 x C) of each channel's weighted least-squares
// polynomial of degree <= 3 (lower when there are fewer distinct times) on
// a lattice of n intervals: for a cubic p on uniform knots,
// c_i = p(tau_i) - h^2 p''(tau_i) / 6 at the control point's knot tau_i.
std::vector<double> PolynomialTarget(const std::vector<double>& times, const std::vector<double>& weights,
                                     const std::vector<double>& values, const std::vector<char>& present,
                                     bool per_channel, int channels, double start, double length, double h,
                                     int n);

// out (n + 3 x C, zeroed by the caller) += B^T W z for the samples z (K x C;
// missing values set to 0 add nothing).
void AccumulateRhs(const std::vector<double>& times, const std::vector<double>& weights, const double* z,
                   int channels, double start, double h, int n, double* out);

// residual -= (lattice at every sample); missing entries stay 0.
void SubtractLevel(const std::vector<double>& lattice, int channels, double start, double h, int n,
                   const std::vector<double>& times, const std::vector<char>& present, bool per_channel,
                   std::vector<double>* residual);

// S^T y for the refinement S of a lattice of n intervals (RefineInto): the
// right-hand side B^T W z of the coarse lattice from the fine one's.
std::vector<double> RefineTranspose(const std::vector<double>& fine, int n, int channels);

// S^T A S for the banded symmetric A of a lattice of 2n intervals (band form) and
// the refinement S from n intervals: the normal matrix of the coarse lattice, in
// the same band form.
std::vector<double> CoarsenBand(const std::vector<double>& fine, int n);

// The same spline on a lattice of half the spacing (2n intervals).
void RefineInto(const std::vector<double>& coarse, int n, int channels, std::vector<double>* out);

// y += alpha x.
void Axpy(double alpha, const double* x, size_t n, double* y);

}  // namespace motionrecon::internal
