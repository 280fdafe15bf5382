// Private: eq. 5 of one frame as a plain least-squares function, for the dense backends.
//
// The unknowns that are free are packed into one vector
//   x = [theta of the active DOF (if the body is free) | r, gamma, root image if
//        unknown (if the camera is free)],
// and the frame's feature terms into one residual vector: each term w rho(|r|^2)
// becomes the residual g(s) r of robust_residual.h, whose squared norm is exactly the
// term and whose Jacobian is exact. The prior of eq. 5 is not a residual here: the
// solvers take it as a diagonal (damped_least_squares.h). FrameProblem::DenseSolve and
// FrameProblem::PackedObjective, defined in packed_function.cc, are built on it.
#pragma once

#include <vector>

#include "damped_least_squares.h"
#include "frame_problem.h"

namespace motionrecon::internal {

class PackedFunction : public LeastSquaresFunction {
 public:
  // The body and/or the camera of `fp` free; fp must outlive this.
  PackedFunction(FrameProblem* fp, bool body, bool camera);

  // For each packed unknown i, the smallest packed j <= i that a common
  // feature depends on (the envelope of J^T J; see SolveDampedLeastSquares).
  std::vector<int> Envelope() const;
  int NumResiduals() const override { return num_residuals_; }
  int NumParameters() const override { return num_params_; }
  int NumBodyParameters() const { return na_; }

  // Packs / unpacks the free parameters.
  void Pack(double* x) const;
  void Unpack(const double* x) const;

  // Residuals and (if not null) the row-major Jacobian at x; x may be null
  // when nothing is free.
  bool Evaluate(const double* x, double* residuals, double* jacobian) const override;

 private:
  FrameProblem* fp_;
  bool body_, camera_;
  int n_, cam_size_, na_ = 0, num_params_ = 0, num_residuals_ = 0;
  std::vector<int> active_;
  mutable std::vector<double> jt_, theta_;
};

}  // namespace motionrecon::internal
