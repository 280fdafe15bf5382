// Private: one frame's least-squares problem of eq. 5 and its solve.
//
// A FrameProblem holds, for one video frame, the FK of the feature points on the
// frame's reference pose, one FeatureCost per present feature and the unknowns
// (theta, the camera rotation r, gamma and, when the root feature is missing, the
// root's image). It is solved by a dense Levenberg-Marquardt (DenseSolve,
// packed_function.h) or, as the options ask, as a ceres::Problem of the same
// objective. SolveFrame runs the joint solve, the paper's alternation
// (Fig. 4) or the camera alone on it and fills the frame's result.
#pragma once

#include <ceres/problem.h>
#include <ceres/solver.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <vector>

#include "cost_functions.h"
#include "motionrecon/pose_solver.h"

namespace motionrecon::internal {

using Clock = std::chrono::steady_clock;

inline double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Everything a frame solve needs, shared read-only between threads.
struct Shared {
  // The problem's solver skeleton, root slot and the initial camera's torso points.
  Shared(const SolverOptions& options, const PoseProblem& problem);

  const SolverOptions& options;
  const PoseProblem& problem;
  SkeletonPtr solver_skeleton;  // DOF map without root translation
  int num_dofs;
  int root_slot;                    // index in problem.points of the root joint, or -1
  std::vector<int> torso_slots;     // slots of pelvis + hips (the paper's 3 points), may be partial
  std::vector<int> fallback_slots;  // other torso points for the initial camera
};

// The slot (index in `points`) of skeleton point `point`, or -1.
inline int SlotOf(const std::vector<int>& points, int point) {
  auto it = std::find(points.begin(), points.end(), point);
  return it == points.end() ? -1 : static_cast<int>(it - points.begin());
}

// The feature (u, v) and the weight of a slot in a frame.
inline const double* Feature(const PoseProblem& p, int frame, int slot) {
  return &p.features[(static_cast<size_t>(frame) * p.points.size() + slot) * 2];
}
inline double Weight(const PoseProblem& p, int frame, int slot) {
  return p.weights[static_cast<size_t>(frame) * p.points.size() + slot];
}

// The per-frame least-squares problem of eq. 5 over (theta, r, gamma[, root image]),
// on the feature points of `slots` (with_prior: with eq. 5's omega |theta|^2).
class FrameProblem {
 public:
  FrameProblem(const Shared& sh, int frame, const std::vector<int>& slots, bool with_prior);

  // Indices of the DOF that move at least one present feature.
  std::vector<int> active_dofs;

  // The Ceres Problem of the same objective, built on first use.
  ceres::Problem& problem();

  int num_features() const { return num_features_; }
  bool root_present() const { return root_present_; }

  // 1/2 sum of squared (robustified, weighted) residuals; false if invalid.
  bool Objective(double* value) {
    return problem().Evaluate(ceres::Problem::EvaluateOptions(), value, nullptr, nullptr, nullptr);
  }

  void SetCamera(const Camera& c);
  Camera GetCamera() const;

  // One Levenberg-Marquardt solve by ceres::Solve with the given blocks free.
  ceres::Solver::Summary Solve(bool body, bool camera);

  FrameKinematics& kinematics() { return *kin_; }

  // The same objective solved by our dense Levenberg-Marquardt
  // (damped_least_squares.h) over the body and/or the camera. Robust losses
  // enter through the square-root rewrite of each feature term
  // (robust_residual.h). Returns
  // false on failure; `iterations` is added to. In packed_function.cc.
  bool DenseSolve(bool body, bool camera, int* iterations, bool* converged);

  // 1/2 of the objective by the packed evaluation (no Ceres Problem). In
  // packed_function.cc.
  double PackedObjective(bool with_prior) const;

  // Whether every feature point is in front of the camera at the current values.
  bool AllInFront() const;

  // eq. 13 at the current values (unweighted, no robust loss; the root
  // feature, when present, projects onto itself and adds nothing); infinity
  // when a feature is behind the camera.
  double Eq13() const;

  const std::vector<FeatureCost*>& costs() const { return cost_ptrs_; }
  const std::vector<int>& feature_points() const { return feature_points_; }  // skeleton point of each cost
  const std::vector<double>& weights() const { return weights_; }
  const Shared& shared() const { return sh_; }

  std::vector<double> theta;
  double rotation[3] = {0.0, 0.0, 0.0};
  double gamma = 1.0;
  double root_image_param[2] = {0.0, 0.0};

 private:
  const Shared& sh_;
  int frame_;
  std::unique_ptr<FrameKinematics> kin_;
  std::vector<int> points_;
  bool root_present_ = false;
  bool with_prior_ = false;
  int num_features_ = 0;
  std::vector<std::unique_ptr<FeatureCost>> costs_;
  std::vector<FeatureCost*> cost_ptrs_;
  std::vector<int> feature_points_;
  std::vector<double> weights_;
  std::unique_ptr<PriorCost> prior_;
  std::unique_ptr<ceres::Problem> problem_;  // last: destroyed first, it refers to the costs
};

// eq. 13 over the present features of a frame, at theta and camera.
double FrameError(const Shared& sh, int frame, const std::vector<double>& theta, const Camera& cam);

// Solves frame `frame` of eq. 5 from the camera `initial` and theta = `warm_theta` (or
// the reference pose when null) with the options' strategy and backend, into `r`.
void SolveFrame(const Shared& sh, int frame, const Camera& initial, const std::vector<double>* warm_theta,
                FrameSolution* r);

}  // namespace motionrecon::internal
