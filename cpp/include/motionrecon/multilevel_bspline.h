// Multilevel B-spline approximation of vector-valued samples over time
// (paper section 5.4; Lee, Wolberg & Shin 1997, "Scattered data interpolation
// with multilevel B-splines", in one dimension).
//
// Samples z_k (C channels) at times t_k are approximated by a uniform cubic
// B-spline f. A hierarchy of control lattices goes from 2-4 intervals (1-3
// for short domains) that span the whole domain down to the finest knot spacing h (halving each
// time); each level fits the residual z_k - (sum of the coarser levels)(t_k).
// The finest spacing is the domain length divided by the smallest power of
// two that brings it to at most the requested knot spacing (so 51 frames at
// spacing 1 use 50 / 64 = 0.78 frames; knot_spacing() tells the one used).
// The levels are then folded into one spline on the finest lattice by exact
// B-spline refinement (subdivision), so evaluation costs one spline.
//
// Per level fit (Method):
//  * kLeastSquares (default): weighted least squares of the level's control
//    points with a ridge (1e-2 of the normal matrix' mean diagonal) that
//    pulls each level towards the coarser levels, and the coarsest towards
//    the samples' best cubic polynomial. Cubic B-splines contain the cubics,
//    so a cubic is reproduced to round-off; control points that samples
//    barely reach (gap edges, levels finer than the samples) stay near the
//    coarse fit instead of overshooting: across a gap the coarser levels
//    carry the fit. A well-sampled level keeps 99% of its detail per level.
//  * kBsplineApproximation: the local "BA" rule of Lee-Wolberg-Shin (each
//    sample proposes control values, each control point takes their
//    w^2-weighted mean); smoother, not exact for polynomials.
//
// Times and the knot spacing share one unit (seconds, or video frames). The
// spline is defined on [start, end] (by default the first and last sample
// time); evaluating outside it is an error, there is no extrapolation.
#pragma once

#include <limits>
#include <vector>

namespace motionrecon {

class MultilevelBSpline {
 public:
  enum class Method { kLeastSquares, kBsplineApproximation };

  struct Options {
    double knot_spacing = 1.0;  // finest knot spacing h (> 0), in time units
    Method method = Method::kLeastSquares;
    // Optional domain; NaN = the sample range. Must contain every sample.
    double start = std::numeric_limits<double>::quiet_NaN();
    double end = std::numeric_limits<double>::quiet_NaN();
  };

  // Fits K samples of C channels.
  //   times:   K values, non-decreasing, finite
  //   values:  K x C row-major; NaN marks a missing value of one channel
  //   weights: K values >= 0 (nullptr = all 1); 0 drops a sample
  // Throws InvalidArgument naming the argument and index for unsorted or
  // non-finite times, negative weights, K = 0, C < 1, a bad spacing or
  // domain, or a channel without any sample.
  static MultilevelBSpline Fit(const double* times, int num_samples, const double* values, int num_channels,
                               const double* weights, const Options& options);

  int num_channels() const { return channels_; }
  double start() const { return start_; }
  double end() const { return end_; }
  double knot_spacing() const { return spacing_; }  // the finest spacing used (<= the requested)
  int num_levels() const { return levels_; }
  // Control points of the folded spline: (intervals + 3) x C row-major;
  // control point i sits at start + (i - 1) * knot_spacing.
  const std::vector<double>& control_points() const { return control_; }
  int num_control_points() const { return static_cast<int>(control_.size()) / channels_; }

  // Values (n x C) and optionally the first and second derivatives with
  // respect to time (n x C each; nullptr to skip) at n times in [start, end]
  // (up to 1e-9 of the domain length); throws InvalidArgument otherwise.
  void Evaluate(const double* times, int n, double* values, double* first = nullptr,
                double* second = nullptr) const;

 private:
  MultilevelBSpline() = default;
  void CheckTimes(const double* times, int n) const;

  int channels_ = 0;
  double start_ = 0.0, end_ = 0.0, spacing_ = 1.0;
  std::vector<double> control_;  // folded spline on the finest lattice
  int levels_ = 0;               // lattices fitted, coarsest to finest
};

}  // namespace motionrecon
