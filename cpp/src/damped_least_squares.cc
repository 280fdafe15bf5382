#include "damped_least_squares.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "envelope_cholesky.h"
#include "simd.h"

namespace motionrecon::internal {
namespace {

// Lower triangle (env[i] <= j <= i) of J^T J for the m x n row-major J, into
// the n x n row-major `jtj`, plus the column sums of squares and J^T f. Zeros
// of J are skipped; the inner loops run over contiguous j and vectorise.
MR_VECTOR_CLONES void NormalEquations(const double* jac, const double* f, int m, int n, const int* env,
                                      double* jtj, double* jtf, double* column_sq, const double* zeros) {
  std::fill(jtj, jtj + static_cast<size_t>(n) * n, 0.0);
  std::fill(jtf, jtf + n, 0.0);
  std::fill(column_sq, column_sq + n, 0.0);
  // Two rows at a time (a feature's u and v rows share their zeros): half the
  // passes over the lower triangle. An odd last row pairs with `zeros` (n zeros).
  for (int r = 0; r < m; r += 2) {
    const double* row0 = jac + static_cast<size_t>(r) * n;
    const double* row1 = r + 1 < m ? row0 + n : zeros;
    const double f0 = f[r], f1 = r + 1 < m ? f[r + 1] : 0.0;
    for (int j = 0; j < n; ++j) {
      jtf[j] += row0[j] * f0 + row1[j] * f1;
      column_sq[j] += row0[j] * row0[j] + row1[j] * row1[j];
    }
    // Left of the pair's first nonzero column both rows are zero: the products start there
    // (a feature of one limb skips the other limbs, which come first in the order).
    int first = -1;
    for (int i = 0; i < n; ++i) {
      const double a0 = row0[i], a1 = row1[i];
      if (a0 == 0.0 && a1 == 0.0) continue;
      if (first < 0) first = i;
      double* gi = jtj + static_cast<size_t>(i) * n;
      for (int j = std::max(env[i], first); j <= i; ++j) gi[j] += a0 * row0[j] + a1 * row1[j];
    }
  }
}

// s^T A s for the symmetric A stored in its lower triangle.
MR_VECTOR_CLONES double QuadraticForm(const double* a, int n, const int* env, const double* s) {
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const double* ai = a + static_cast<size_t>(i) * n;
    sum += s[i] * (ai[i] * s[i] + 2.0 * SimdDot(ai + env[i], s + env[i], i - env[i]));
  }
  return sum;
}

double Cost(const std::vector<double>& r, int m, const double* prior, const double* x, int n) {
  double sum = 0.0;
  for (int i = 0; i < m; ++i) sum += r[i] * r[i];
  for (int k = 0; k < n; ++k) sum += prior[k] * x[k] * x[k];
  return 0.5 * sum;
}

}  // namespace

DampedLeastSquaresSummary SolveDampedLeastSquares(const LeastSquaresFunction& f, const double* prior,
                                                  const int* envelope, const DampedLeastSquaresOptions& o,
                                                  double* x, DampedLeastSquaresWorkspace* ws) {
  using Summary = DampedLeastSquaresSummary;
  Summary summary;
  const int m = f.NumResiduals(), n = f.NumParameters();
  const size_t nn = static_cast<size_t>(n) * n;
  ws->residuals.resize(m);
  ws->trial_residuals.resize(m);
  ws->jacobian.resize(static_cast<size_t>(m) * n);
  ws->jtj.resize(nn);
  ws->factor.resize(nn);
  for (auto* v : {&ws->g, &ws->scaling, &ws->step, &ws->dx, &ws->trial_x, &ws->column}) v->resize(n);
  ws->zeros.assign(n, 0.0);
  if (envelope) {
    ws->envelope.assign(envelope, envelope + n);
  } else {
    ws->envelope.assign(n, 0);
  }
  const int* env = ws->envelope.data();
  double* jtj = ws->jtj.data();
  double* g = ws->g.data();
  double* s = ws->scaling.data();

  // The Jacobi-scaled normal equations at x (TinySolver's scaling, fixed at
  // the first linearisation): jtj = S (J^T J + P) S, g = -S (J^T f + P x).
  double cost = 0.0, gradient_max = 0.0;
  bool first = true;
  auto linearize = [&]() {
    if (!f.Evaluate(x, ws->residuals.data(), ws->jacobian.data())) return false;
    NormalEquations(ws->jacobian.data(), ws->residuals.data(), m, n, env, jtj, g, ws->column.data(),
                    ws->zeros.data());
    if (first) {
      for (int k = 0; k < n; ++k) s[k] = 1.0 / (1.0 + std::sqrt(ws->column[k] + prior[k]));
      first = false;
    }
    gradient_max = 0.0;
    for (int i = 0; i < n; ++i) {
      double* ji = jtj + static_cast<size_t>(i) * n;
      ji[i] += prior[i];
      for (int j = env[i]; j <= i; ++j) ji[j] *= s[i] * s[j];
      g[i] = -s[i] * (g[i] + prior[i] * x[i]);
      gradient_max = std::max(gradient_max, std::abs(g[i]));
    }
    cost = Cost(ws->residuals, m, prior, x, n);
    // A NaN would slip through max() and the tolerance tests below.
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(g[i])) return false;
    }
    return std::isfinite(cost);
  };

  if (!linearize()) {
    summary.status = Summary::kInvalidStart;
    return summary;
  }
  summary.initial_cost = summary.final_cost = cost;
  if (gradient_max < o.gradient_tolerance) {
    summary.status = Summary::kGradientTooSmall;
    return summary;
  }
  if (cost < o.cost_threshold) {
    summary.status = Summary::kCostTooSmall;
    return summary;
  }
  double u = 1.0 / o.initial_trust_region_radius, v = 2.0;
  for (summary.iterations = 1; summary.iterations < o.max_iterations; ++summary.iterations) {
    for (int i = 0; i < n; ++i) {
      const size_t row = static_cast<size_t>(i) * n;
      std::copy(jtj + row + env[i], jtj + row + i + 1, ws->factor.data() + row + env[i]);
    }
    for (int i = 0; i < n; ++i) {
      const double d = jtj[static_cast<size_t>(i) * n + i];
      ws->factor[static_cast<size_t>(i) * n + i] += u * std::min(std::max(d, 1e-6), 1e32);
    }
    if (!EnvelopeCholesky(ws->factor.data(), n, env)) {
      u *= v, v *= 2.0;  // not numerically positive definite: damp more
      continue;
    }
    double* step = ws->step.data();
    std::copy(g, g + n, step);
    EnvelopeForward(ws->factor.data(), n, n, env, step);
    EnvelopeBackward(ws->factor.data(), n, n, env, step);
    double dx_norm = 0.0, x_norm = 0.0;
    for (int k = 0; k < n; ++k) {
      ws->dx[k] = s[k] * step[k];
      dx_norm += ws->dx[k] * ws->dx[k];
      x_norm += x[k] * x[k];
    }
    if (std::sqrt(dx_norm) < o.parameter_tolerance * (std::sqrt(x_norm) + o.parameter_tolerance)) {
      summary.status = Summary::kStepTooSmall;
      break;
    }
    for (int k = 0; k < n; ++k) ws->trial_x[k] = x[k] + ws->dx[k];
    const bool ok = f.Evaluate(ws->trial_x.data(), ws->trial_residuals.data(), nullptr);
    const double trial_cost = ok ? Cost(ws->trial_residuals, m, prior, ws->trial_x.data(), n)
                                 : std::numeric_limits<double>::infinity();
    const double change = cost - trial_cost;
    double model = 0.0;  // the decrease the linear model predicts, g.step - 1/2 step^T jtj step
    for (int k = 0; k < n; ++k) model += g[k] * step[k];
    model -= 0.5 * QuadraticForm(jtj, n, env, step);
    const double rho = change / model;
    const bool small_change = ok && std::abs(change) < o.function_tolerance * cost;
    if (ok && rho > 0.0) {
      std::copy(ws->trial_x.begin(), ws->trial_x.end(), x);
      cost = trial_cost;
      if (small_change) {
        summary.status = Summary::kCostChangeTooSmall;
        break;
      }
      if (!linearize()) {  // f was evaluated here, but its Jacobian or gradient is not finite
        summary.status = Summary::kNumericalFailure;
        break;
      }
      if (gradient_max < o.gradient_tolerance) {
        summary.status = Summary::kGradientTooSmall;
        break;
      }
      if (cost < o.cost_threshold) {
        summary.status = Summary::kCostTooSmall;
        break;
      }
      const double t = 2.0 * rho - 1.0;
      u *= std::max(1.0 / 3.0, 1.0 - t * t * t);
      v = 2.0;
    } else {
      if (small_change) {
        summary.status = Summary::kCostChangeTooSmall;
        break;
      }
      u *= v, v *= 2.0;
    }
  }
  summary.final_cost = cost;
  return summary;
}

std::string EnvelopeViolation(const double* jac, int m, int n, const int* env) {
  for (int r = 0; r < m; ++r) {
    const double* row = jac + static_cast<size_t>(r) * n;
    int first = -1;  // the row's first nonzero column
    for (int i = 0; i < n; ++i) {
      if (row[i] == 0.0) continue;
      if (first < 0) first = i;
      if (first < env[i]) {
        return "Jacobian row " + std::to_string(r) + " couples unknowns " + std::to_string(first) + " and " +
               std::to_string(i) + " outside the envelope (" + std::to_string(env[i]) + ")";
      }
    }
  }
  return "";
}

}  // namespace motionrecon::internal
