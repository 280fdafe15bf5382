// Private: Levenberg-Marquardt for the frame problems of the pose solver.
//
// Minimises  1/2 |f(x)|^2 + 1/2 sum_k p_k x_k^2  over x in R^n, where f has
// m residuals and p >= 0 is a diagonal quadratic prior (eq. 5's omega |theta|^2
// on the body unknowns, 0 on the camera). The step, damping and acceptance
// rules are those of ceres::TinySolver (Jacobi-scaled normal equations,
// Nielsen's damping update), so the two give the same iterates up to
// rounding; what differs is the linear algebra. TinySolver sees the prior as
// n more residual rows and forms the full dense (m + n) x n product J^T J; here
// the prior enters the normal equations as a diagonal, J^T J is accumulated
// over the m data rows only, and both it and the Cholesky factorisation of the
// damped system stay inside the matrix's envelope (profile): with the
// unknowns ordered children before parents and the camera last, a limb's
// DOF couple only with their own limb and the shared trunk and camera, so
// most of the lower triangle is structurally zero and its fill-in stays zero.
// The kernels are compiled for AVX2 + FMA as well as the baseline and chosen
// at load time (simd.h).
#pragma once

#include <string>
#include <vector>

namespace motionrecon::internal {

// f: R^n -> R^m with its Jacobian.
class LeastSquaresFunction {
 public:
  virtual ~LeastSquaresFunction() = default;
  virtual int NumResiduals() const = 0;
  virtual int NumParameters() const = 0;
  // Writes the m residuals and, when `jacobian` is not null, the m x n
  // Jacobian row by row (row i = d residual_i / dx). Returns false where f
  // cannot be evaluated (a step there is rejected).
  virtual bool Evaluate(const double* x, double* residuals, double* jacobian) const = 0;
};

struct DampedLeastSquaresOptions {
  int max_iterations = 50;
  // Stop when max |scaled gradient| < gradient_tolerance (absolute, as in
  // TinySolver), when |dx| < parameter_tolerance (|x| + parameter_tolerance),
  // when an accepted or rejected step changes the cost by less than
  // function_tolerance times the current cost (relative, as in ceres::Solve;
  // TinySolver's is absolute), or when the cost falls below cost_threshold
  // (absolute, TinySolver's default: an exact fit, nothing left to gain).
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;
  double function_tolerance = 1e-6;
  double cost_threshold = 2.220446049250313e-16;
  double initial_trust_region_radius = 1e4;
};

struct DampedLeastSquaresSummary {
  enum Status {
    kGradientTooSmall,
    kStepTooSmall,
    kCostChangeTooSmall,
    kCostTooSmall,
    kMaxIterations,
    kInvalidStart,      // f, its Jacobian or the gradient is not finite at the start
    kNumericalFailure,  // the Jacobian or the gradient became non-finite at an accepted point
  };
  Status status = kMaxIterations;
  int iterations = 0;  // counted as TinySolver counts them
  double initial_cost = 0.0;
  double final_cost = 0.0;  // 1/2 |f|^2 + 1/2 sum p x^2
};

// Buffers kept between solves (one per thread).
struct DampedLeastSquaresWorkspace {
  std::vector<double> residuals, trial_residuals, jacobian, jtj, factor, g, scaling, step, dx, trial_x,
      column, zeros;
  std::vector<int> envelope;
};

// Solves in place from x. `prior` has n entries (p_k >= 0). `envelope`
// (n entries, or null for a dense problem) gives for each unknown i the
// smallest j <= i such that some residual depends on both x_i and x_j;
// derivatives outside that pattern must be zero (EnvelopeViolation checks a Jacobian).
DampedLeastSquaresSummary SolveDampedLeastSquares(const LeastSquaresFunction& f, const double* prior,
                                                  const int* envelope,
                                                  const DampedLeastSquaresOptions& options, double* x,
                                                  DampedLeastSquaresWorkspace* workspace);

// "" if the row-major m x n Jacobian `jac` fits `envelope` (two nonzeros of a row at columns
// j < i need j >= envelope[i]), else the first row and columns that do not.
std::string EnvelopeViolation(const double* jac, int m, int n, const int* envelope);

}  // namespace motionrecon::internal
