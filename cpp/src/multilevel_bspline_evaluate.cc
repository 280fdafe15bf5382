// Evaluation of a fitted multilevel B-spline (its folded spline).
#include <algorithm>
#include <cmath>
#include <string>

#include "motionrecon/multilevel_bspline.h"
#include "motionrecon/status.h"
#include "multilevel_bspline_lattice.h"
#include "simd.h"

namespace motionrecon {
namespace {

using internal::Basis;
using internal::Basis1;
using internal::Basis2;
using internal::Locate;

// A lattice's value at t and, where asked, its first and second derivatives in
// time.
inline void EvaluateLattice(const std::vector<double>& lattice, int channels, double start, double h, int n,
                            double t, double* value, double* first, double* second) {
  double u, b[4];
  const int i = Locate(t, start, h, n, &u);
  const double* rows = &lattice[static_cast<size_t>(i) * channels];
  auto combine = [&](const double w[4], double scale, double* out) {
    for (int c = 0; c < channels; ++c) {
      out[c] = scale * (w[0] * rows[c] + w[1] * rows[channels + c] + w[2] * rows[2 * channels + c] +
                        w[3] * rows[3 * channels + c]);
    }
  };
  Basis(u, b);
  combine(b, 1.0, value);
  if (first) {
    Basis1(u, b);
    combine(b, 1.0 / h, first);
  }
  if (second) {
    Basis2(u, b);
    combine(b, 1.0 / (h * h), second);
  }
}

}  // namespace

void MultilevelBSpline::CheckTimes(const double* times, int n) const {
  const double tol = 1e-9 * std::max(1.0, end_ - start_);
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(times[i]) || times[i] < start_ - tol || times[i] > end_ + tol) {
      throw InvalidArgument("MultilevelBSpline::Evaluate: times[" + std::to_string(i) +
                            "] = " + std::to_string(times[i]) + " is outside the domain [" +
                            std::to_string(start_) + ", " + std::to_string(end_) + "]");
    }
  }
}

namespace {
MR_VECTOR_CLONES void EvaluateMany(const std::vector<double>& lattice, int channels, double start, double h,
                                   int intervals, const double* times, int n, double* values, double* first,
                                   double* second) {
  if (!first && !second) {  // the common case, as one tight loop
    for (int i = 0; i < n; ++i) {
      double u, b[4];
      const int k = Locate(times[i], start, h, intervals, &u);
      Basis(u, b);
      const double* r0 = &lattice[static_cast<size_t>(k) * channels];
      const double* r1 = r0 + channels;
      const double* r2 = r1 + channels;
      const double* r3 = r2 + channels;
      double* out = values + static_cast<size_t>(i) * channels;
      for (int c = 0; c < channels; ++c) out[c] = b[0] * r0[c] + b[1] * r1[c] + b[2] * r2[c] + b[3] * r3[c];
    }
    return;
  }
  for (int i = 0; i < n; ++i) {
    EvaluateLattice(lattice, channels, start, h, intervals, times[i],
                    values + static_cast<size_t>(i) * channels,
                    first ? first + static_cast<size_t>(i) * channels : nullptr,
                    second ? second + static_cast<size_t>(i) * channels : nullptr);
  }
}
}  // namespace

void MultilevelBSpline::Evaluate(const double* times, int n, double* values, double* first,
                                 double* second) const {
  CheckTimes(times, n);
  EvaluateMany(control_, channels_, start_, spacing_, num_control_points() - 3, times, n, values, first,
               second);
}

}  // namespace motionrecon
