// Private: the camera alone fitted to one frame's features at a fixed pose — the pose
// solver's camera_only strategy (SolveFrame) and the fits behind paper 5.3's initial camera
// (InitialCameraOf).
//
// The objective is FrameProblem's with the body held: eq. 5's feature terms of the frame's
// present features (the root's, which projects onto itself, left out), each robustified as
// robust_residual.h rewrites it; the prior is a constant. Only the camera moves, so the
// feature points' root-relative positions are computed once (one FK per frame) and every
// evaluation rotates them by one exp(r). The unknowns, residuals and the solver
// (SolveDampedLeastSquares, dense: every camera unknown moves every feature) are those of
// FrameProblem::DenseSolve(false, true), so both give the same iterates up to rounding
// (tests/cpp/pose_solver_test.cc checks it); this one does no allocation per evaluation and
// builds no cost objects, no kinematics and no Ceres problem.
#pragma once

#include <vector>

#include "damped_least_squares.h"
#include "frame_problem.h"
#include "motionrecon/camera.h"

namespace motionrecon::internal {

class CameraFit : public LeastSquaresFunction {
 public:
  // The present features among `slots` (indices into the problem's points) of frame
  // `frame`; `positions[i]` is the root-relative world position of slot slots[i]'s point.
  CameraFit(const Shared& sh, int frame, const std::vector<int>& slots, const Vec3* positions);

  int NumResiduals() const override { return 2 * num_features(); }
  // r (3), gamma, and the root's image when the root feature is missing.
  int NumParameters() const override { return root_present_ ? 4 : 6; }
  bool Evaluate(const double* x, double* residuals, double* jacobian) const override;

  int num_features() const { return static_cast<int>(points_.size()); }
  bool root_present() const { return root_present_; }
  // `camera` with its root image the root feature where that is present (what the fit holds).
  Camera Held(Camera camera) const {
    if (root_present_) camera.root_image = root_image_;
    return camera;
  }

  void Pack(const Camera& camera, double* x) const;
  // The camera of x (its root image the root feature when that is present).
  Camera Unpack(const double* x) const;

  // Whether every feature point is in front of `camera`.
  bool AllInFront(const Camera& camera) const;
  // 1/2 the sum of the robustified feature terms (FrameProblem::PackedObjective(false)).
  double Objective(const Camera& camera) const;
  // eq. 13 (unweighted, no robust loss); infinity when a feature is behind the camera.
  double Eq13(const Camera& camera) const;

  // The Levenberg-Marquardt solve from *camera (FrameProblem::DenseSolve(false, true)):
  // false on failure (a start with a feature behind the camera, a numerical failure);
  // `iterations` is added to.
  bool Solve(Camera* camera, int* iterations, bool* converged) const;

 private:
  const SolverOptions& o_;
  bool root_present_ = false;
  Vec2 root_image_{0.0};
  std::vector<Vec3> points_;
  std::vector<Vec2> observed_;
  std::vector<double> weights_;
};

// The root-relative world positions of every point of the problem's points list in frame
// `frame` at the correction `theta` (null: the reference pose), in `positions` (one per slot).
void FramePointPositions(const Shared& sh, int frame, const double* theta, std::vector<Vec3>* positions);

}  // namespace motionrecon::internal
