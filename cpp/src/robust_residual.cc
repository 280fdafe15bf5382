#include "robust_residual.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace motionrecon::internal {

std::unique_ptr<ceres::LossFunction> MakeLoss(const SolverOptions& o, double weight) {
  ceres::LossFunction* rho = nullptr;
  if (o.loss == RobustLoss::kHuber) rho = new ceres::HuberLoss(o.loss_scale);
  if (o.loss == RobustLoss::kCauchy) rho = new ceres::CauchyLoss(o.loss_scale);
  if (rho == nullptr && weight == 1.0) return nullptr;
  return std::make_unique<ceres::ScaledLoss>(rho, weight, ceres::TAKE_OWNERSHIP);
}

void WeightedLoss(const SolverOptions& o, double w, double s, double out[3]) {
  if (o.loss == RobustLoss::kNone) {
    out[0] = w * s, out[1] = w, out[2] = 0.0;
    return;
  }
  if (o.loss == RobustLoss::kHuber) {
    // Ceres' HuberLoss(a) (rho = s up to b = a^2, 2 a sqrt(s) - b beyond; the same
    // formulas, so the same values as the ceres::Problem backend's loss), without
    // constructing one per term.
    const double a = o.loss_scale, b = a * a;
    if (s > b) {
      const double r = std::sqrt(s);
      out[0] = 2.0 * a * r - b;
      out[1] = std::max(std::numeric_limits<double>::min(), a / r);
      out[2] = -out[1] / (2.0 * s);
    } else {
      out[0] = s, out[1] = 1.0, out[2] = 0.0;
    }
  } else {
    // Ceres' CauchyLoss (rho = b log(1 + s / b), b = scale^2), with log1p: Ceres' log(1 + x)
    // loses the digits of a small x.
    const double b = o.loss_scale * o.loss_scale, inv = 1.0 / (1.0 + s / b);
    out[0] = b * std::log1p(s / b), out[1] = inv, out[2] = -inv * inv / b;
  }
  out[0] *= w, out[1] *= w, out[2] *= w;
}

namespace {

// h(x) = log1p(x) / x and h'(x) for x >= 0 (h(0) = 1, h'(0) = -1/2): the Cauchy loss's
// g(s)^2 = w h(s / b). Below x = 1e-3 h' by its series (the closed form cancels).
void CauchyRatio(double x, double* h, double* dh) {
  if (x < 1e-3) {
    *h = x == 0.0 ? 1.0 : std::log1p(x) / x;
    *dh = -0.5 + x * (2.0 / 3.0 + x * (-0.75 + x * (0.8 - x * 5.0 / 6.0)));
    return;
  }
  *h = std::log1p(x) / x;
  *dh = (x / (1.0 + x) - std::log1p(x)) / (x * x);
}

}  // namespace

RobustResidual::RobustResidual(const SolverOptions& options, double weight, const double r[2]) {
  r_[0] = r[0], r_[1] = r[1];
  const double sq = r[0] * r[0] + r[1] * r[1];
  if (options.loss == RobustLoss::kCauchy) {
    // g^2 = w rho(s) / s = w h(s / b) in closed form: exact down to s = 0.
    const double b = options.loss_scale * options.loss_scale;
    double h, dh;
    CauchyRatio(sq / b, &h, &dh);
    g_ = std::sqrt(weight * h);
    dg_ = g_ > 0.0 ? weight * dh / (2.0 * g_ * b) : 0.0;
    return;
  }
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
