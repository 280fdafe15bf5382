#include "robust_residual.h"

#include <cmath>

namespace motionrecon::internal {

std::unique_ptr<ceres::LossFunction> MakeLoss(const PoseSolverOptions& o, double weight) {
  ceres::LossFunction* rho = nullptr;
  if (o.loss == RobustLoss::kHuber) rho = new ceres::HuberLoss(o.loss_scale);
  if (o.loss == RobustLoss::kCauchy) rho = new ceres::CauchyLoss(o.loss_scale);
  if (rho == nullptr && weight == 1.0) return nullptr;
  return std::make_unique<ceres::ScaledLoss>(rho, weight, ceres::TAKE_OWNERSHIP);
}

void WeightedLoss(const PoseSolverOptions& o, double w, double s, double out[3]) {
  if (o.loss == RobustLoss::kNone) {
    out[0] = w * s, out[1] = w, out[2] = 0.0;
    return;
  }
  if (o.loss == RobustLoss::kHuber) {
    ceres::HuberLoss(o.loss_scale).Evaluate(s, out);
  } else {
    ceres::CauchyLoss(o.loss_scale).Evaluate(s, out);
  }
  out[0] *= w, out[1] *= w, out[2] *= w;
}

RobustResidual::RobustResidual(const PoseSolverOptions& options, double weight, const double r[2]) {
  r_[0] = r[0], r_[1] = r[1];
  const double sq = r[0] * r[0] + r[1] * r[1];
  double rho[3];
  WeightedLoss(options, weight, sq, rho);
  if (sq > 1e-300) {
    g_ = std::sqrt(rho[0] / sq);
    dg_ = (rho[1] * sq - rho[0]) / (2.0 * g_ * sq * sq);
    // A zero g or a g' that does not compute: leave the g' term out.
    if (!(g_ > 0.0) || !std::isfinite(dg_)) dg_ = 0.0;
  } else {
    // s^2 would underflow: the limits at s = 0.
    g_ = std::sqrt(rho[1]);
    dg_ = g_ > 0.0 ? rho[2] / (4.0 * g_) : 0.0;
  }
}

}  // namespace motionrecon::internal
