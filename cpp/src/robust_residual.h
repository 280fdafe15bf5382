// Private: the robust loss rho of eq. 5's feature terms, for both kinds of backend.
//
// A feature term of eq. 5 is w rho(s), where s = |r|^2 and r is the feature's 2D
// reprojection residual. The ceres::Problem backend gives Ceres the loss itself
// (MakeLoss). The dense backends minimise a plain sum of squares, so there each term
// becomes the residual g(s) r with
//   g(s) = sqrt(w rho(s) / s),
// whose squared norm g^2 s is exactly the term. Differentiating it exactly, with
// J = dr/dx:
//   d(g r)/dx = g J + r g'(s) 2 r^T J,   g'(s) = (w rho'(s) s - w rho(s)) / (2 g s^2),
// and at s = 0 the limits g = sqrt(w rho'(0)), g' = w rho''(0) / (4 g).
//
// With the Cauchy loss (rho = b log(1 + s / b), b = scale^2) g and g' are computed in
// closed form, g^2 = w log1p(x) / x with x = s / b, exact down to s = 0 (Ceres' own
// CauchyLoss, used by the ceres::Problem backend, evaluates log(1 + x), whose relative
// error eps / x made g inexact below s ~ 1e-9 b and 0 below ~1e-16 b).
#pragma once

#include <ceres/loss_function.h>

#include <memory>

#include "motionrecon/pose_solver.h"

namespace motionrecon::internal {

// The Ceres loss of a feature term of weight `weight`: weight * rho, or null when that
// is the identity (no robust loss and weight 1).
std::unique_ptr<ceres::LossFunction> MakeLoss(const SolverOptions& options, double weight);

// w rho(s) in out[0] and its first two derivatives in s in out[1], out[2] (rho is the
// identity without a robust loss).
void WeightedLoss(const SolverOptions& options, double w, double s, double out[3]);

// One feature term w rho(|r|^2), r in R^2, rewritten as the residual g(s) r.
class RobustResidual {
 public:
  RobustResidual(const SolverOptions& options, double weight, const double r[2]);

  double scale() const { return g_; }              // g(s)
  double scale_derivative() const { return dg_; }  // g'(s)
  double residual(int i) const { return g_ * r_[i]; }

  // From one column (j0, j1) of dr/dx, the same column of d(g r)/dx.
  void Column(double j0, double j1, double* out0, double* out1) const {
    const double common = 2.0 * dg_ * (r_[0] * j0 + r_[1] * j1);
    *out0 = g_ * j0 + r_[0] * common;
    *out1 = g_ * j1 + r_[1] * common;
  }

 private:
  double r_[2];
  double g_ = 1.0, dg_ = 0.0;
};

}  // namespace motionrecon::internal
