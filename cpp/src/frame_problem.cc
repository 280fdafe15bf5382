#include "frame_problem.h"

#include <algorithm>
#include <cmath>

#include "camera_fit.h"
#include "initial_camera.h"
#include "motionrecon/camera.h"
#include "motionrecon/forward_kinematics.h"
#include "robust_residual.h"

namespace motionrecon::internal {

Shared::Shared(const SolverOptions& o, const PoseProblem& p)
    : options(o),
      problem(p),
      solver_skeleton(std::make_shared<const Skeleton>(WithoutRootTranslation(*p.skeleton))),
      num_dofs(SolverDofCount(*p.skeleton)),
      root_slot(SlotOf(p.points, 0)) {
  if (p.torso_points.empty() && p.fallback_torso_points.empty()) {
    TorsoPoints torso = DefaultTorsoPoints(*p.skeleton, p.points);
    torso_slots = std::move(torso.torso);
    fallback_slots = std::move(torso.fallback);
    return;
  }
  for (int point : p.torso_points) torso_slots.push_back(SlotOf(p.points, point));
  for (int point : p.fallback_torso_points) fallback_slots.push_back(SlotOf(p.points, point));
}

FrameProblem::FrameProblem(const Shared& sh, int frame, const std::vector<int>& slots, bool with_prior)
    : sh_(sh), frame_(frame) {
  const PoseProblem& p = sh.problem;
  std::vector<Quat> base(p.reference.begin() + static_cast<size_t>(frame) * p.skeleton->num_joints(),
                         p.reference.begin() + static_cast<size_t>(frame + 1) * p.skeleton->num_joints());
  std::vector<int> points;
  for (int s : slots) points.push_back(p.points[s]);
  kin_ = std::make_unique<FrameKinematics>(sh.solver_skeleton, std::move(base), points);
  points_ = points;
  root_present_ = sh.root_slot >= 0 && Weight(p, frame, sh.root_slot) > 0.0;
  const Vec2 root_image = root_present_
                              ? Vec2(Feature(p, frame, sh.root_slot)[0], Feature(p, frame, sh.root_slot)[1])
                              : Vec2(0.0);
  theta.assign(sh.num_dofs, 0.0);
  with_prior_ = with_prior;
  for (size_t i = 0; i < slots.size(); ++i) {
    const int s = slots[i];
    if (s == sh.root_slot || Weight(p, frame, s) <= 0.0) continue;
    const double* f = Feature(p, frame, s);
    costs_.push_back(std::make_unique<FeatureCost>(kin_.get(), static_cast<int>(i), Vec2(f[0], f[1]),
                                                   sh.options.focal_length, !root_present_, root_image));
    cost_ptrs_.push_back(costs_.back().get());
    feature_points_.push_back(points[i]);
    weights_.push_back(Weight(p, frame, s));
    ++num_features_;
  }
  if (root_present_) root_image_param[0] = root_image.x, root_image_param[1] = root_image.y;
  // DOF that move no present feature only meet the prior, whose optimum is 0:
  // the packed solve leaves them out.
  const Skeleton& sk = *sh.solver_skeleton;
  const DofMap& dm = sk.dof_map();
  std::vector<char> moves(sh.num_dofs, 0);
  for (size_t i = 0; i < slots.size(); ++i) {
    if (slots[i] == sh.root_slot || Weight(p, frame, slots[i]) <= 0.0) continue;
    const int pt = points[i];
    for (int a = sk.FirstMovingJoint(pt); a >= 0; a = sk.parent(a)) {
      for (int k = 0; k < dm.joint_dofs(a); ++k) moves[dm.joint_offset(a) + k] = 1;
    }
  }
  for (int k = 0; k < sh.num_dofs; ++k) {
    if (moves[k]) active_dofs.push_back(k);
  }
}

ceres::Problem& FrameProblem::problem() {
  if (problem_) return *problem_;
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  problem_ = std::make_unique<ceres::Problem>(po);
  for (size_t t = 0; t < costs_.size(); ++t) {
    auto loss = MakeLoss(sh_.options, weights_[t]);
    if (root_present_) {
      problem_->AddResidualBlock(costs_[t].get(), loss.release(), theta.data(), rotation, &gamma);
    } else {
      problem_->AddResidualBlock(costs_[t].get(), loss.release(), theta.data(), rotation, &gamma,
                                 root_image_param);
    }
  }
  if (with_prior_ && sh_.num_dofs > 0) {
    prior_ = std::make_unique<PriorCost>(sh_.num_dofs, sh_.options.prior_weight);
    problem_->AddResidualBlock(prior_.get(), nullptr, theta.data());
  }
  if (num_features_ > 0) {
    problem_->SetParameterLowerBound(&gamma, 0, 1e-9);
  }
  return *problem_;
}

void FrameProblem::SetCamera(const Camera& c) {
  rotation[0] = c.rotation.x, rotation[1] = c.rotation.y, rotation[2] = c.rotation.z;
  gamma = c.gamma;
  if (!root_present_) root_image_param[0] = c.root_image.x, root_image_param[1] = c.root_image.y;
}

Camera FrameProblem::GetCamera() const {
  Camera c;
  c.rotation = Vec3(rotation[0], rotation[1], rotation[2]);
  c.gamma = gamma;
  c.root_image = Vec2(root_image_param[0], root_image_param[1]);
  return c;
}

ceres::Solver::Summary FrameProblem::Solve(bool body, bool camera) {
  ceres::Problem& pr = problem();
  auto set = [&](double* block, bool variable) {
    if (!pr.HasParameterBlock(block)) return;
    if (variable)
      pr.SetParameterBlockVariable(block);
    else
      pr.SetParameterBlockConstant(block);
  };
  set(theta.data(), body);
  set(rotation, camera);
  set(&gamma, camera);
  if (!root_present_) set(root_image_param, camera);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  so.max_num_iterations = sh_.options.max_iterations;
  so.function_tolerance = sh_.options.function_tolerance;
  so.gradient_tolerance = sh_.options.gradient_tolerance;
  so.parameter_tolerance = sh_.options.parameter_tolerance;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &pr, &summary);
  return summary;
}

bool FrameProblem::AllInFront() const {
  const double* params[4] = {theta.data(), rotation, &gamma, root_image_param};
  for (const FeatureCost* c : cost_ptrs_) {
    double r[2];
    if (!c->Evaluate(params, r, nullptr)) return false;
  }
  return true;
}

double FrameProblem::Eq13() const {
  const double* params[4] = {theta.data(), rotation, &gamma, root_image_param};
  double e = 0.0;
  for (const FeatureCost* c : cost_ptrs_) {
    double r[2];
    if (!c->Evaluate(params, r, nullptr)) return INFINITY;
    e += r[0] * r[0] + r[1] * r[1];
  }
  return e;
}

double FrameError(const Shared& sh, int frame, const std::vector<double>& theta, const Camera& cam) {
  const PoseProblem& p = sh.problem;
  const int nj = p.skeleton->num_joints();
  std::vector<Quat> base(p.reference.begin() + static_cast<size_t>(frame) * nj,
                         p.reference.begin() + static_cast<size_t>(frame + 1) * nj);
  FkWorkspace ws(*sh.solver_skeleton);
  PoseWithDofs(*sh.solver_skeleton, Vec3(0.0), base.data(), theta.empty() ? nullptr : theta.data(), &ws);
  double e = 0.0;
  for (size_t s = 0; s < p.points.size(); ++s) {
    if (Weight(p, frame, s) <= 0.0) continue;
    Vec2 u;
    if (!Project(cam, sh.options.focal_length, ws.positions[p.points[s]], &u)) return INFINITY;
    const double* f = Feature(p, frame, s);
    e += (f[0] - u.x) * (f[0] - u.x) + (f[1] - u.y) * (f[1] - u.y);
  }
  return e;
}

namespace {

// SolveFrame of the camera_only strategy on the dense backend: the pose held, only the
// camera solved (camera_fit.h: the same objective and iterates as the frame problem's
// DenseSolve(false, true), without building it).
void SolveCameraOnly(const Shared& sh, int frame, const Camera& initial,
                     const std::vector<double>* warm_theta, FrameSolution* r, Clock::time_point start) {
  const PoseProblem& p = sh.problem;
  r->theta = warm_theta ? *warm_theta : std::vector<double>(sh.num_dofs, 0.0);
  thread_local std::vector<Vec3> positions;
  FramePointPositions(sh, frame, r->theta.empty() ? nullptr : r->theta.data(), &positions);
  thread_local std::vector<int> all;
  all.resize(p.points.size());
  for (size_t s = 0; s < all.size(); ++s) all[s] = static_cast<int>(s);
  const CameraFit fit(sh, frame, all, positions.data());
  Camera cam = fit.Held(initial);
  r->initial_camera_value = initial;
  if (warm_theta) {
    // (The initial error is at the reference pose, as the frame problem's path has it.)
    thread_local std::vector<Vec3> reference_positions;
    FramePointPositions(sh, frame, nullptr, &reference_positions);
    r->initial_error = CameraFit(sh, frame, all, reference_positions.data()).Eq13(cam);
  } else {
    r->initial_error = fit.Eq13(cam);
  }
  if (!fit.root_present()) r->flags |= kRootImageEstimated;
  bool converged = false;
  const bool failed = !fit.Solve(&cam, &r->iterations, &converged);
  r->rounds = 1;
  r->camera = cam;
  if (failed) {
    // (As the frame problem's path: the reference pose and the initial camera.)
    r->flags |= kSolverFailure;
    r->theta.assign(sh.num_dofs, 0.0);
    r->camera = initial;
    FramePointPositions(sh, frame, nullptr, &positions);
  }
  if (converged && !failed) r->flags |= kConverged;
  if (!converged) r->flags |= kIterationLimit;
  const CameraFit at(sh, frame, all, positions.data());
  const Camera held = at.Held(r->camera);
  r->error = at.Eq13(held);
  double prior = 0.0;
  for (double t : r->theta) prior += t * t;
  r->objective = 2.0 * at.Objective(held) + sh.options.prior_weight * prior;
  r->time_seconds = Seconds(start, Clock::now());
}

}  // namespace

void SolveFrame(const Shared& sh, int frame, const Camera& initial, const std::vector<double>* warm_theta,
                FrameSolution* r) {
  const auto start = Clock::now();
  if (sh.options.strategy == SolveStrategy::kCameraOnly && sh.options.backend == SolverBackend::kDenseLm) {
    SolveCameraOnly(sh, frame, initial, warm_theta, r, start);
    return;
  }
  std::vector<int> all(sh.problem.points.size());
  for (size_t s = 0; s < all.size(); ++s) all[s] = static_cast<int>(s);
  FrameProblem fp(sh, frame, all, true);
  fp.SetCamera(initial);
  r->initial_camera_value = initial;
  r->initial_error = fp.Eq13();
  if (warm_theta) fp.theta = *warm_theta;
  if (!fp.root_present()) r->flags |= kRootImageEstimated;
  const SolverOptions& o = sh.options;
  bool converged = false, limited = false, failed = false;
  auto account = [&](const ceres::Solver::Summary& s) {
    r->iterations += std::max(0, static_cast<int>(s.iterations.size()) - 1);
    converged = s.termination_type == ceres::CONVERGENCE;
    limited |= s.termination_type == ceres::NO_CONVERGENCE;
    failed |= !s.IsSolutionUsable();
  };
  if (o.backend == SolverBackend::kDenseLm) {
    auto dense_step = [&](bool body, bool camera) {
      bool conv = false;
      failed |= !fp.DenseSolve(body, camera, &r->iterations, &conv);
      converged = conv;
      limited |= !conv;
    };
    if (o.strategy == SolveStrategy::kJoint || o.strategy == SolveStrategy::kCameraOnly) {
      dense_step(o.strategy == SolveStrategy::kJoint, true);
      r->rounds = 1;
    } else {
      double previous = fp.PackedObjective(true);
      for (int round = 0; round < o.max_rounds; ++round) {
        limited = false;
        dense_step(false, true);
        dense_step(true, false);
        r->rounds = round + 1;
        const double value = fp.PackedObjective(true);
        if (!(previous - value > o.round_tolerance * std::max(previous, 1e-300))) break;
        previous = value;
        if (round + 1 == o.max_rounds) limited = true;
      }
    }
  } else if (o.strategy == SolveStrategy::kJoint || o.strategy == SolveStrategy::kCameraOnly) {
    account(fp.Solve(o.strategy == SolveStrategy::kJoint, true));
    r->rounds = 1;
  } else {
    double previous = INFINITY;
    fp.Objective(&previous);
    for (int round = 0; round < o.max_rounds; ++round) {
      account(fp.Solve(false, true));
      account(fp.Solve(true, false));
      r->rounds = round + 1;
      double value = INFINITY;
      fp.Objective(&value);
      if (!(previous - value > o.round_tolerance * std::max(previous, 1e-300))) break;
      previous = value;
      if (round + 1 == o.max_rounds) limited = true;
    }
  }
  r->theta = fp.theta;
  r->camera = fp.GetCamera();
  if (failed) {
    r->flags |= kSolverFailure;
    r->theta.assign(sh.num_dofs, 0.0);
    r->camera = initial;
  }
  if (converged && !failed) r->flags |= kConverged;
  if (limited) r->flags |= kIterationLimit;
  fp.theta = r->theta;
  fp.SetCamera(r->camera);
  r->error = fp.Eq13();
  r->objective = 2.0 * fp.PackedObjective(true);
  r->time_seconds = Seconds(start, Clock::now());
}

}  // namespace motionrecon::internal
