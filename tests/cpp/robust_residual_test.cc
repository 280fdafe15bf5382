// The robust loss of the pose solver's dense backends (private header cpp/src/robust_residual.h):
// the derivatives of w rho(s) and of the rewritten residual g(s) r against finite
// differences, for each loss, near s = 0 and around the Huber kink s = scale^2.
#include "robust_residual.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

namespace motionrecon::internal {
namespace {

constexpr double kWeight = 0.7;
constexpr double kScale = 0.05;
constexpr double kKink = kScale * kScale;  // Huber: rho(s) = s up to here, 2 scale sqrt(s) - scale^2 beyond

SolverOptions WithLoss(RobustLoss loss) {
  SolverOptions o;
  o.loss = loss;
  o.loss_scale = kScale;
  return o;
}

std::string Name(RobustLoss loss) {
  return loss == RobustLoss::kNone ? "none" : loss == RobustLoss::kHuber ? "huber" : "cauchy";
}

// f'(s) by central differences, or one-sided (three points) when s - h < 0.
double Derivative(const std::function<double(double)>& f, double s, double h) {
  if (s - h < 0.0) return (-3.0 * f(s) + 4.0 * f(s + h) - f(s + 2.0 * h)) / (2.0 * h);
  return (f(s + h) - f(s - h)) / (2.0 * h);
}

double Loss(const SolverOptions& o, double s, int k) {
  double out[3];
  WeightedLoss(o, kWeight, s, out);
  return out[k];
}

const RobustLoss kLosses[] = {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kCauchy};

TEST(RobustResidual, WeightedLossDerivativesMatchFiniteDifferences) {
  const double h = 1e-5 * kKink;  // well inside the 1e-3 kKink gap to the kink
  for (RobustLoss loss : kLosses) {
    const SolverOptions o = WithLoss(loss);
    for (double s : {0.0, 1e-3 * kKink, 0.5 * kKink, kKink * (1.0 - 1e-3), kKink, kKink * (1.0 + 1e-3),
                     4.0 * kKink, 400.0 * kKink}) {
      SCOPED_TRACE(Name(loss) + " s = " + std::to_string(s / kKink) + " kink");
      const double d1 = Derivative([&](double x) { return Loss(o, x, 0); }, s, h);
      // At the kink rho' is continuous (checked) but rho'' jumps: the difference there is
      // only first-order accurate.
      const double tolerance = s == kKink ? 1e-5 : 1e-7;
      EXPECT_NEAR(Loss(o, s, 1), d1, tolerance * (1.0 + std::abs(d1)));
      if (s == kKink) continue;
      const double d2 = Derivative([&](double x) { return Loss(o, x, 1); }, s, h);
      EXPECT_NEAR(Loss(o, s, 2), d2, 1e-6 * (1.0 + std::abs(d2)));
    }
    // The weight scales all three.
    double unweighted[3], weighted[3];
    WeightedLoss(o, 1.0, 3.0 * kKink, unweighted);
    WeightedLoss(o, kWeight, 3.0 * kKink, weighted);
    for (int k = 0; k < 3; ++k) {
      EXPECT_DOUBLE_EQ(weighted[k], kWeight * unweighted[k]) << Name(loss) << " " << k;
    }
  }
}

// r with |r|^2 = s, in a direction that mixes both components.
std::vector<double> ResidualWithSquaredNorm(double s) { return {0.6 * std::sqrt(s), -0.8 * std::sqrt(s)}; }

TEST(RobustResidual, HuberIsCeresHuberLoss) {
  // The dense backends' Huber and the ceres::Problem backend's (ceres::HuberLoss, scaled by
  // the weight): the same values, to the bit, on both sides of the kink.
  const SolverOptions o = WithLoss(RobustLoss::kHuber);
  const ceres::HuberLoss huber(kScale);
  for (double s : {0.0, 1e-3 * kKink, 0.5 * kKink, kKink, kKink * (1.0 + 1e-12), 4.0 * kKink, 1e6 * kKink}) {
    double ours[3], theirs[3];
    WeightedLoss(o, kWeight, s, ours);
    huber.Evaluate(s, theirs);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(ours[k], kWeight * theirs[k]) << "s = " << s << " k = " << k;
  }
}

TEST(RobustResidual, SquaredNormIsTheTerm) {
  for (RobustLoss loss : kLosses) {
    const SolverOptions o = WithLoss(loss);
    for (double s : {1e-20, 1e-3 * kKink, kKink, 4.0 * kKink, 400.0 * kKink}) {
      const std::vector<double> r = ResidualWithSquaredNorm(s);
      const RobustResidual term(o, kWeight, r.data());
      const double sq = term.residual(0) * term.residual(0) + term.residual(1) * term.residual(1);
      const double exact_s = r[0] * r[0] + r[1] * r[1];
      EXPECT_NEAR(sq, Loss(o, exact_s, 0), 1e-14 * Loss(o, exact_s, 0)) << Name(loss) << " s " << s;
    }
  }
}

TEST(RobustResidual, ScaleDerivativeMatchesFiniteDifferences) {
  for (RobustLoss loss : kLosses) {
    const SolverOptions o = WithLoss(loss);
    auto g = [&](double s) { return RobustResidual(o, kWeight, ResidualWithSquaredNorm(s).data()).scale(); };
    // At s = 0 exactly the scale and its derivative are the limits sqrt(w rho'(0)) and
    // w rho''(0) / (4 g): they must continue g(s) of s > 0.
    const RobustResidual at_zero(o, kWeight, std::vector<double>{0.0, 0.0}.data());
    EXPECT_NEAR(at_zero.scale(), std::sqrt(kWeight), 1e-15) << Name(loss);
    const double d0 = Derivative(g, 0.0, 1e-3 * kKink);
    EXPECT_NEAR(at_zero.scale_derivative(), d0, 1e-4 * (1.0 + std::abs(d0))) << Name(loss);
    const double small = 1e-4 * kKink;
    const double taylor = at_zero.scale() + at_zero.scale_derivative() * small;
    EXPECT_NEAR(g(small), taylor, 1e-3 * std::abs(at_zero.scale_derivative() * small) + 1e-14) << Name(loss);
    const double h = 1e-5 * kKink;
    for (double s : {1e-3 * kKink, 0.5 * kKink, kKink * (1.0 - 1e-3), kKink * (1.0 + 1e-3), 4.0 * kKink,
                     400.0 * kKink}) {
      const RobustResidual term(o, kWeight, ResidualWithSquaredNorm(s).data());
      const double d = Derivative(g, s, h);
      EXPECT_NEAR(term.scale_derivative(), d, 1e-6 * (1.0 + std::abs(d))) << Name(loss) << " s " << s / kKink;
    }
  }
}

// The 2 x 2 Jacobian of g(|r|^2) r with respect to r: from Column, and by central differences.
void ExpectJacobianMatches(const SolverOptions& o, const std::vector<double>& r, double tolerance) {
  const RobustResidual term(o, kWeight, r.data());
  double exact[2][2];  // exact[i][k] = d (g r)_i / d r_k
  term.Column(1.0, 0.0, &exact[0][0], &exact[1][0]);
  term.Column(0.0, 1.0, &exact[0][1], &exact[1][1]);
  // Small enough not to step over the Huber kink from the points below (1e-3 kKink away
  // in s, 2.5e-5 in |r|).
  const double h = 1e-5 * (1.0 + std::hypot(r[0], r[1]));
  for (int k = 0; k < 2; ++k) {
    std::vector<double> plus = r, minus = r;
    plus[k] += h, minus[k] -= h;
    const RobustResidual p(o, kWeight, plus.data()), m(o, kWeight, minus.data());
    for (int i = 0; i < 2; ++i) {
      const double fd = (p.residual(i) - m.residual(i)) / (2.0 * h);
      EXPECT_NEAR(exact[i][k], fd, tolerance * (1.0 + std::abs(fd))) << "d residual " << i << " / d r " << k;
    }
  }
}

TEST(RobustResidual, JacobianMatchesFiniteDifferences) {
  for (RobustLoss loss : kLosses) {
    const SolverOptions o = WithLoss(loss);
    SCOPED_TRACE(Name(loss));
    // s = 0 exactly, s below 1e-300 (the limit branch) and small s above it (the Cauchy
    // loss's closed form and its series, robust_residual.h).
    ExpectJacobianMatches(o, {0.0, 0.0}, 1e-7);
    ExpectJacobianMatches(o, {3e-160, -4e-160}, 1e-7);
    for (double small : {1e-16, 1e-12 * kKink, 1e-6 * kKink, 0.9e-3 * kKink, 1.1e-3 * kKink}) {
      ExpectJacobianMatches(o, ResidualWithSquaredNorm(small), 1e-7);
    }
    for (double s : {0.5 * kKink, kKink * (1.0 - 1e-3), kKink * (1.0 + 1e-3), 4.0 * kKink, 400.0 * kKink}) {
      SCOPED_TRACE("s = " + std::to_string(s / kKink) + " kink");
      ExpectJacobianMatches(o, ResidualWithSquaredNorm(s), 1e-7);
    }
    // On the kink the Jacobian is continuous but not differentiable: there the central
    // difference is only first-order accurate (an error ~ h / scale).
    ExpectJacobianMatches(o, ResidualWithSquaredNorm(kKink), 1e-4);
  }
}

// Column applies the chain rule to any column of dr/dx: a nonlinear r(x) of three unknowns.
// The Cauchy term stays exact where 1 + s / b rounds to 1: g^2 s is the loss to full
// precision, and g is sqrt(w (1 - x / 2)) to first order, not 0.
TEST(RobustResidual, CauchyIsExactNearZero) {
  const SolverOptions o = WithLoss(RobustLoss::kCauchy);
  for (double x : {1e-20, 1e-17, 1e-12, 1e-8}) {
    const double s = x * kKink;
    const RobustResidual term(o, kWeight, ResidualWithSquaredNorm(s).data());
    const double series_g = std::sqrt(kWeight * (1.0 - x / 2.0 + x * x / 3.0));
    EXPECT_NEAR(term.scale(), series_g, 1e-15) << "x " << x;
    const double series_dg = kWeight * (-0.5 + 2.0 * x / 3.0) / (2.0 * series_g * kKink);
    EXPECT_NEAR(term.scale_derivative(), series_dg, 1e-12 * std::abs(series_dg)) << "x " << x;
  }
  // g' is continuous where its series hands over to the closed form (x = 1e-3): across
  // 2e-12 in x it moves by ~3e-12 of itself, a truncated series or a cancelling closed
  // form by far more.
  auto dg = [&](double x) {
    return RobustResidual(o, kWeight, ResidualWithSquaredNorm(x * kKink).data()).scale_derivative();
  };
  EXPECT_NEAR(dg(1e-3 * (1.0 - 1e-9)), dg(1e-3 * (1.0 + 1e-9)), 1e-10 * std::abs(dg(1e-3)));
}

TEST(RobustResidual, ColumnsFollowTheChainRule) {
  auto r_of = [](const double* x, double* r) {
    r[0] = 0.04 * std::sin(x[0]) + 0.02 * x[1] * x[2];
    r[1] = 0.03 * x[1] - 0.01 * x[0] * x[0] + 0.05 * std::cos(x[2]) - 0.04;
  };
  auto dr_dx = [](const double* x, int k, double* j) {
    const double col[3][2] = {
        {0.04 * std::cos(x[0]), -0.02 * x[0]}, {0.02 * x[2], 0.03}, {0.02 * x[1], -0.05 * std::sin(x[2])}};
    j[0] = col[k][0], j[1] = col[k][1];
  };
  for (RobustLoss loss : kLosses) {
    const SolverOptions o = WithLoss(loss);
    const std::vector<std::vector<double>> points = {{0.3, -0.7, 1.1}, {1.5, 2.0, -0.4}, {-2.0, 0.1, 0.2}};
    for (const std::vector<double>& x : points) {
      double r[2];
      r_of(x.data(), r);
      const RobustResidual term(o, kWeight, r);
      for (int k = 0; k < 3; ++k) {
        double j[2], column[2];
        dr_dx(x.data(), k, j);
        term.Column(j[0], j[1], &column[0], &column[1]);
        const double h = 1e-6;
        std::vector<double> plus = x, minus = x;
        plus[k] += h, minus[k] -= h;
        double rp[2], rm[2];
        r_of(plus.data(), rp);
        r_of(minus.data(), rm);
        const RobustResidual p(o, kWeight, rp), m(o, kWeight, rm);
        for (int i = 0; i < 2; ++i) {
          const double fd = (p.residual(i) - m.residual(i)) / (2.0 * h);
          EXPECT_NEAR(column[i], fd, 1e-7 * (1.0 + std::abs(fd)))
              << Name(loss) << " x" << k << " residual " << i;
        }
      }
    }
  }
}

}  // namespace
}  // namespace motionrecon::internal
