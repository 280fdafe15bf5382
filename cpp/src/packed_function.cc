#include "packed_function.h"

#include <algorithm>
#include <cmath>

#include "robust_residual.h"

namespace motionrecon::internal {

PackedFunction::PackedFunction(FrameProblem* fp, bool body, bool camera)
    : fp_(fp),
      body_(body),
      camera_(camera),
      n_(fp->shared().num_dofs),
      cam_size_(fp->root_present() ? 4 : 6) {
  // Children before parents (DOF of later joints first; the DOF map
  // numbers joints parents first), the camera last: the envelope of the
  // normal equations is then small (damped_least_squares.h).
  if (body_) active_.assign(fp->active_dofs.rbegin(), fp->active_dofs.rend());
  na_ = static_cast<int>(active_.size());
  num_params_ = na_ + (camera_ ? cam_size_ : 0);
  num_residuals_ = 2 * static_cast<int>(fp->costs().size());
  jt_.resize(2 * n_);
  theta_.resize(n_);
}

std::vector<int> PackedFunction::Envelope() const {
  std::vector<int> packed_of(n_, -1);
  for (int i = 0; i < na_; ++i) packed_of[active_[i]] = i;
  std::vector<int> env(num_params_);
  for (int i = 0; i < num_params_; ++i) env[i] = i;
  const Skeleton& sk = *fp_->shared().solver_skeleton;
  const DofMap& dm = sk.dof_map();
  std::vector<int> deps;
  for (int pt : fp_->feature_points()) {
    deps.clear();
    for (int a = sk.FirstMovingJoint(pt); a >= 0; a = sk.parent(a)) {
      for (int k = 0; k < dm.joint_dofs(a); ++k) {
        const int i = packed_of[dm.joint_offset(a) + k];
        if (i >= 0) deps.push_back(i);
      }
    }
    if (camera_) {
      for (int k = 0; k < cam_size_; ++k) deps.push_back(na_ + k);
    }
    if (deps.empty()) continue;
    const int first = *std::min_element(deps.begin(), deps.end());
    for (int i : deps) env[i] = std::min(env[i], first);
  }
  return env;
}

void PackedFunction::Pack(double* x) const {
  int k = 0;
  for (int i : active_) x[k++] = fp_->theta[i];
  if (camera_) {
    for (int i = 0; i < 3; ++i) x[k++] = fp_->rotation[i];
    x[k++] = fp_->gamma;
    if (cam_size_ == 6) x[k++] = fp_->root_image_param[0], x[k++] = fp_->root_image_param[1];
  }
}

void PackedFunction::Unpack(const double* x) const {
  int k = 0;
  for (int i : active_) fp_->theta[i] = x[k++];
  if (camera_) {
    for (int i = 0; i < 3; ++i) fp_->rotation[i] = x[k++];
    fp_->gamma = x[k++];
    if (cam_size_ == 6) fp_->root_image_param[0] = x[k++], fp_->root_image_param[1] = x[k++];
  }
}

bool PackedFunction::Evaluate(const double* x, double* residuals, double* jacobian) const {
  // Parameter blocks: free ones from x, fixed ones from the frame problem.
  std::copy(fp_->theta.begin(), fp_->theta.end(), theta_.begin());
  for (int i = 0; i < na_; ++i) theta_[active_[i]] = x[i];
  const double* cam = camera_ ? x + na_ : nullptr;
  double rotation[3], gamma, root[2];
  for (int i = 0; i < 3; ++i) rotation[i] = cam ? cam[i] : fp_->rotation[i];
  gamma = cam ? cam[3] : fp_->gamma;
  root[0] = (cam && cam_size_ == 6) ? cam[4] : fp_->root_image_param[0];
  root[1] = (cam && cam_size_ == 6) ? cam[5] : fp_->root_image_param[1];
  const double* params[4] = {theta_.data(), rotation, &gamma, root};
  double jr[6], jg[2], jroot[4];
  double* blocks[4] = {na_ > 0 ? jt_.data() : nullptr, camera_ ? jr : nullptr, camera_ ? jg : nullptr,
                       camera_ ? jroot : nullptr};
  const int np = num_params_;
  const int cam_col = na_;
  const SolverOptions& o = fp_->shared().options;
  for (size_t t = 0; t < fp_->costs().size(); ++t) {
    double r[2];
    if (!fp_->costs()[t]->Evaluate(params, r, jacobian ? blocks : nullptr)) return false;
    const RobustResidual term(o, fp_->weights()[t], r);
    residuals[2 * t] = term.residual(0);
    residuals[2 * t + 1] = term.residual(1);
    if (!jacobian) continue;
    double* row0 = jacobian + 2 * t * static_cast<size_t>(np);
    double* row1 = row0 + np;
    auto put = [&](int col, double j0, double j1) { term.Column(j0, j1, &row0[col], &row1[col]); };
    for (int i = 0; i < na_; ++i) put(i, jt_[active_[i]], jt_[n_ + active_[i]]);
    if (camera_) {
      for (int k = 0; k < 3; ++k) put(cam_col + k, jr[k], jr[3 + k]);
      put(cam_col + 3, jg[0], jg[1]);
      if (cam_size_ == 6) {
        put(cam_col + 4, jroot[0], jroot[2]);
        put(cam_col + 5, jroot[1], jroot[3]);
      }
    }
  }
  return true;
}

bool FrameProblem::DenseSolve(bool body, bool camera, int* iterations, bool* converged) {
  if (body) {
    // DOF that move no feature sit at the prior's optimum (a warm start may have moved them).
    std::vector<double> kept(theta.size(), 0.0);
    for (int k : active_dofs) kept[k] = theta[k];
    theta = kept;
  }
  PackedFunction fn(this, body, camera);
  if (num_features_ == 0 || fn.NumParameters() == 0) return true;
  // Neither solver checks that its start can be evaluated (a feature
  // behind the camera): a start that cannot is a failure, not a convergence.
  if (!AllInFront()) {
    *converged = false;
    return false;
  }
  const int n = fn.NumParameters();
  std::vector<double> x(n), prior(n, 0.0);
  fn.Pack(x.data());
  for (int k = 0; k < fn.NumBodyParameters(); ++k) prior[k] = sh_.options.prior_weight;
  DampedLeastSquaresOptions lo;
  lo.max_iterations = sh_.options.max_iterations;
  lo.gradient_tolerance = sh_.options.gradient_tolerance;
  lo.parameter_tolerance = sh_.options.parameter_tolerance;
  lo.function_tolerance = sh_.options.function_tolerance;
  thread_local DampedLeastSquaresWorkspace workspace;
  const std::vector<int> envelope = fn.Envelope();
  const DampedLeastSquaresSummary summary =
      SolveDampedLeastSquares(fn, prior.data(), envelope.data(), lo, x.data(), &workspace);
  if (summary.status == DampedLeastSquaresSummary::kInvalidStart ||
      summary.status == DampedLeastSquaresSummary::kNumericalFailure) {
    *converged = false;
    return false;
  }
  fn.Unpack(x.data());
  *iterations += std::max(0, summary.iterations);
  *converged = summary.status != DampedLeastSquaresSummary::kMaxIterations;
  return std::isfinite(summary.final_cost) && summary.final_cost >= 0.0;
}

double FrameProblem::PackedObjective(bool with_prior) const {
  PackedFunction fn(const_cast<FrameProblem*>(this), false, false);
  std::vector<double> r(fn.NumResiduals());
  if (!fn.Evaluate(nullptr, r.data(), nullptr)) return INFINITY;
  double sum = 0.0;
  for (double v : r) sum += v * v;
  if (with_prior) {
    for (double t : theta) sum += sh_.options.prior_weight * t * t;
  }
  return 0.5 * sum;  // (inactive DOF are 0, so the full prior equals the packed one)
}

}  // namespace motionrecon::internal
