#include "motionrecon/pose_solver.h"

#include <ceres/problem.h>
#include <ceres/solver.h>
#include <ceres/tiny_solver.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <sstream>

#include "damped_least_squares.h"
#include "focal_length_search.h"
#include "motionrecon/cost_functions.h"
#include "motionrecon/status.h"
#include "parallel_for.h"
#include "robust_residual.h"

namespace motionrecon {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Starting headings of the initial-camera fit, evenly around the vertical.
constexpr int kCameraStarts = 4;

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Everything a frame solve needs, shared read-only between threads.
struct Shared {
  const PoseSolverOptions& options;
  const PoseProblem& problem;
  SkeletonPtr solver_skeleton;  // DOF map without root translation
  int num_dofs;
  int root_slot;                 // index in problem.points of the root joint, or -1
  std::vector<int> torso_slots;  // slots of pelvis + hips (the paper's 3 points), may be partial
  std::vector<int> fallback_slots;  // other torso points for the initial camera
  // MOTIONRECON_CHECK_ENVELOPE set: check every Jacobian against its envelope (tests).
  bool check_envelope = std::getenv("MOTIONRECON_CHECK_ENVELOPE") != nullptr;
};

const double* Feature(const PoseProblem& p, int frame, int slot) {
  return &p.features[(static_cast<size_t>(frame) * p.points.size() + slot) * 2];
}
double Weight(const PoseProblem& p, int frame, int slot) {
  return p.weights[static_cast<size_t>(frame) * p.points.size() + slot];
}

// Camera-relevant feature count: the root feature carries no information
// once it fixes the root image, and costs two unknowns when missing.
bool EnoughFeatures(const Shared& sh, int frame) {
  int present = 0;
  for (size_t s = 0; s < sh.problem.points.size(); ++s) {
    if (static_cast<int>(s) != sh.root_slot && Weight(sh.problem, frame, s) > 0.0) ++present;
  }
  const bool root_present = sh.root_slot >= 0 && Weight(sh.problem, frame, sh.root_slot) > 0.0;
  return root_present ? present >= 2 : present >= 3;
}

// The per-frame least-squares problem of eq. 5 over (theta, r, gamma[, root image]).
class FrameProblem {
 public:
  FrameProblem(const Shared& sh, int frame, const std::vector<int>& slots, bool with_prior)
      : sh_(sh), frame_(frame) {
    const PoseProblem& p = sh.problem;
    std::vector<Quat> base(p.reference.begin() + static_cast<size_t>(frame) * p.skeleton->num_joints(),
                           p.reference.begin() + static_cast<size_t>(frame + 1) * p.skeleton->num_joints());
    std::vector<int> points;
    for (int s : slots) points.push_back(p.points[s]);
    kin_ = std::make_unique<FrameKinematics>(sh.solver_skeleton, std::move(base), points);
    points_ = points;
    root_present_ = sh.root_slot >= 0 && Weight(p, frame, sh.root_slot) > 0.0;
    const Vec2 root_image = root_present_ ? Vec2(Feature(p, frame, sh.root_slot)[0], Feature(p, frame, sh.root_slot)[1])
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
      for (int a = pt < sk.num_joints() ? sk.parent(pt) : sk.point_joint(pt); a >= 0; a = sk.parent(a)) {
        for (int k = 0; k < dm.joint_dofs(a); ++k) moves[dm.joint_offset(a) + k] = 1;
      }
    }
    for (int k = 0; k < sh.num_dofs; ++k) {
      if (moves[k]) active_dofs.push_back(k);
    }
  }

  // Indices of the DOF that move at least one present feature.
  std::vector<int> active_dofs;

  // The Ceres Problem of the same objective, built on first use.
  ceres::Problem& problem() {
    if (problem_) return *problem_;
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
    problem_ = std::make_unique<ceres::Problem>(po);
    for (size_t t = 0; t < costs_.size(); ++t) {
      auto loss = internal::MakeLoss(sh_.options, weights_[t]);
      if (root_present_) {
        problem_->AddResidualBlock(costs_[t].get(), loss.release(), theta.data(), rotation, &gamma);
      } else {
        problem_->AddResidualBlock(costs_[t].get(), loss.release(), theta.data(), rotation, &gamma, root_image_param);
      }
    }
    if (with_prior_ && sh_.num_dofs > 0) {
      prior_ = std::make_unique<PriorCost>(sh_.num_dofs, sh_.options.prior_weight);
      problem_->AddResidualBlock(prior_.get(), nullptr, theta.data());
    }
    if (num_features_ > 0) {
      problem_->SetParameterLowerBound(&gamma, 0, 1e-9);
      const auto& lo = sh_.options.lower_bounds;
      const auto& hi = sh_.options.upper_bounds;
      for (size_t k = 0; k < lo.size(); ++k) {
        if (std::isfinite(lo[k])) problem_->SetParameterLowerBound(theta.data(), k, lo[k]);
        if (std::isfinite(hi[k])) problem_->SetParameterUpperBound(theta.data(), k, hi[k]);
      }
    }
    return *problem_;
  }

  int num_features() const { return num_features_; }
  bool root_present() const { return root_present_; }

  // 1/2 sum of squared (robustified, weighted) residuals; false if invalid.
  bool Objective(double* value) {
    return problem().Evaluate(ceres::Problem::EvaluateOptions(), value, nullptr, nullptr, nullptr);
  }

  void SetCamera(const Camera& c) {
    rotation[0] = c.rotation.x, rotation[1] = c.rotation.y, rotation[2] = c.rotation.z;
    gamma = c.gamma;
    if (!root_present_) root_image_param[0] = c.root_image.x, root_image_param[1] = c.root_image.y;
  }
  Camera GetCamera() const {
    Camera c;
    c.rotation = Vec3(rotation[0], rotation[1], rotation[2]);
    c.gamma = gamma;
    c.root_image = Vec2(root_image_param[0], root_image_param[1]);
    return c;
  }

  // One Levenberg-Marquardt solve with the given blocks free.
  ceres::Solver::Summary Solve(bool body, bool camera) {
    ceres::Problem& pr = problem();
    auto set = [&](double* block, bool variable) {
      if (!pr.HasParameterBlock(block)) return;
      if (variable) pr.SetParameterBlockVariable(block);
      else pr.SetParameterBlockConstant(block);
    };
    set(theta.data(), body);
    set(rotation, camera);
    set(&gamma, camera);
    if (!root_present_) set(root_image_param, camera);
    ceres::Solver::Options so;
    so.linear_solver_type = sh_.options.dense_solver == DenseSolver::kQr ? ceres::DENSE_QR
                                                                        : ceres::DENSE_NORMAL_CHOLESKY;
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

  FrameKinematics& kinematics() { return *kin_; }

  // The same objective solved by a dense Levenberg-Marquardt over the body
  // and/or the camera: ours (damped_least_squares.h) or ceres::TinySolver,
  // as the options ask. Robust losses enter through the square-root
  // reformulation of each feature term (PackedFunction). No bounds. Returns
  // false on failure; `iterations` is added to.
  bool DenseSolve(bool body, bool camera, int* iterations, bool* converged);

  // 1/2 of the objective by the packed evaluation (no Ceres Problem).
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

// The frame's feature terms as one residual vector: x = [theta (if the body
// is free) | r, gamma, root image if unknown (if the camera is free)]. A
// feature term w rho(|r|^2) becomes the residual g(s) r of robust_residual.h,
// whose squared norm is exactly the term and whose Jacobian is exact. The
// prior of eq. 5 is not a residual here: the solvers take it as a diagonal.
class PackedFunction : public internal::LeastSquaresFunction {
 public:
  PackedFunction(FrameProblem* fp, bool body, bool camera)
      : fp_(fp), body_(body), camera_(camera), n_(fp->shared().num_dofs), cam_size_(fp->root_present() ? 4 : 6) {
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

  // For each packed unknown i, the smallest packed j <= i that a common
  // feature depends on (the envelope of J^T J; see SolveDampedLeastSquares).
  std::vector<int> Envelope() const {
    std::vector<int> packed_of(n_, -1);
    for (int i = 0; i < na_; ++i) packed_of[active_[i]] = i;
    std::vector<int> env(num_params_);
    for (int i = 0; i < num_params_; ++i) env[i] = i;
    const Skeleton& sk = *fp_->shared().solver_skeleton;
    const DofMap& dm = sk.dof_map();
    std::vector<int> deps;
    for (int pt : fp_->feature_points()) {
      deps.clear();
      for (int a = pt < sk.num_joints() ? sk.parent(pt) : sk.point_joint(pt); a >= 0; a = sk.parent(a)) {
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
  int NumResiduals() const override { return num_residuals_; }
  int NumParameters() const override { return num_params_; }
  int NumBodyParameters() const { return na_; }

  // Packs / unpacks the free parameters.
  void Pack(double* x) const {
    int k = 0;
    for (int i : active_) x[k++] = fp_->theta[i];
    if (camera_) {
      for (int i = 0; i < 3; ++i) x[k++] = fp_->rotation[i];
      x[k++] = fp_->gamma;
      if (cam_size_ == 6) x[k++] = fp_->root_image_param[0], x[k++] = fp_->root_image_param[1];
    }
  }
  void Unpack(const double* x) const {
    int k = 0;
    for (int i : active_) fp_->theta[i] = x[k++];
    if (camera_) {
      for (int i = 0; i < 3; ++i) fp_->rotation[i] = x[k++];
      fp_->gamma = x[k++];
      if (cam_size_ == 6) fp_->root_image_param[0] = x[k++], fp_->root_image_param[1] = x[k++];
    }
  }

  // Residuals and (if not null) the row-major Jacobian at x; x may be null
  // when nothing is free.
  bool Evaluate(const double* x, double* residuals, double* jacobian) const override {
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
    const PoseSolverOptions& o = fp_->shared().options;
    for (size_t t = 0; t < fp_->costs().size(); ++t) {
      double r[2];
      if (!fp_->costs()[t]->Evaluate(params, r, jacobian ? blocks : nullptr)) return false;
      const internal::RobustResidual term(o, fp_->weights()[t], r);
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

 private:
  FrameProblem* fp_;
  bool body_, camera_;
  int n_, cam_size_, na_ = 0, num_params_ = 0, num_residuals_ = 0;
  std::vector<int> active_;
  mutable std::vector<double> jt_, theta_;
};

// The same objective for ceres::TinySolver, which takes the prior as n more
// residual rows sqrt(p_k) x_k and a column-major Jacobian (the comparison
// backend; the default solver uses the diagonal directly).
class StackedFunction {
 public:
  using Scalar = double;
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = Eigen::Dynamic };
  StackedFunction(const PackedFunction& f, const std::vector<double>& prior)
      : f_(f), m_(f.NumResiduals()), n_(f.NumParameters()) {
    for (int k = 0; k < n_; ++k) {
      if (prior[k] > 0.0) rows_.push_back(k), sqrt_prior_.push_back(std::sqrt(prior[k]));
    }
    row_major_.resize(static_cast<size_t>(m_) * n_);
  }
  int NumResiduals() const { return m_ + static_cast<int>(rows_.size()); }
  int NumParameters() const { return n_; }
  bool operator()(const double* x, double* residuals, double* jacobian) const {
    const int total = NumResiduals();
    const bool ok = f_.Evaluate(x, residuals, jacobian ? row_major_.data() : nullptr);
    if (!ok) {
      // TinySolver does not look at the return value of a trial step:
      // make the step's cost huge so that it is rejected.
      std::fill(residuals, residuals + total, 1e6);
      return false;
    }
    for (size_t i = 0; i < rows_.size(); ++i) residuals[m_ + i] = sqrt_prior_[i] * x[rows_[i]];
    if (jacobian) {
      std::fill(jacobian, jacobian + static_cast<size_t>(total) * n_, 0.0);
      for (int r = 0; r < m_; ++r) {
        for (int c = 0; c < n_; ++c) jacobian[static_cast<size_t>(c) * total + r] = row_major_[static_cast<size_t>(r) * n_ + c];
      }
      for (size_t i = 0; i < rows_.size(); ++i) jacobian[static_cast<size_t>(rows_[i]) * total + m_ + i] = sqrt_prior_[i];
    }
    return true;
  }

 private:
  const PackedFunction& f_;
  int m_, n_;
  std::vector<int> rows_;
  std::vector<double> sqrt_prior_;
  mutable std::vector<double> row_major_;
};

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
  if (sh_.options.backend == SolverBackend::kTinySolver) {
    StackedFunction stacked(fn, prior);
    using Solver = ceres::TinySolver<StackedFunction>;
    Solver solver;
    Solver::Parameters xs = Eigen::Map<Solver::Parameters>(x.data(), n);
    const double start_cost = PackedObjective(true);
    solver.options.max_num_iterations = sh_.options.max_iterations;
    solver.options.gradient_tolerance = sh_.options.gradient_tolerance;
    solver.options.parameter_tolerance = sh_.options.parameter_tolerance;
    // TinySolver's function tolerance is absolute, on changes of |f|^2 (twice
    // the cost): make it that fraction of the starting cost (ours is relative
    // to the current cost, which TinySolver cannot express).
    solver.options.function_tolerance = 2.0 * sh_.options.function_tolerance * std::max(start_cost, 1e-300);
    const auto& summary = solver.Solve(stacked, &xs);
    fn.Unpack(xs.data());
    *iterations += std::max(0, summary.iterations);
    *converged = summary.status != Solver::HIT_MAX_ITERATIONS;
    return std::isfinite(summary.final_cost) && summary.final_cost >= 0.0;
  }
  using internal::DampedLeastSquaresSummary;
  internal::DampedLeastSquaresOptions lo;
  lo.max_iterations = sh_.options.max_iterations;
  lo.gradient_tolerance = sh_.options.gradient_tolerance;
  lo.parameter_tolerance = sh_.options.parameter_tolerance;
  lo.function_tolerance = sh_.options.function_tolerance;
  thread_local internal::DampedLeastSquaresWorkspace workspace;
  lo.check_envelope = sh_.check_envelope;
  const std::vector<int> envelope = fn.Envelope();
  const DampedLeastSquaresSummary summary =
      internal::SolveDampedLeastSquares(fn, prior.data(), envelope.data(), lo, x.data(), &workspace);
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

// eq. 13 over the present features of a frame, at theta and camera.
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

// Paper 5.3: the camera from the pelvis and both hips of the reference pose,
// by least squares, from several starting orientations; among the local
// minima (a weak-perspective view of three points has a mirror ambiguity),
// the one that best explains all the frame's features. Falls back to other
// torso points. Returns false if the frame has too few of them.
bool InitialCameraOf(const Shared& sh, int frame, Camera* out, InitialCamera* source) {
  const PoseProblem& p = sh.problem;
  const bool root_present = sh.root_slot >= 0 && Weight(p, frame, sh.root_slot) > 0.0;
  auto present = [&](const std::vector<int>& slots) {
    std::vector<int> out_slots;
    for (int s : slots) {
      if (Weight(p, frame, s) > 0.0 && s != sh.root_slot) out_slots.push_back(s);
    }
    return out_slots;
  };
  std::vector<int> use = present(sh.torso_slots);
  *source = InitialCamera::kPelvisAndHips;
  const size_t needed = root_present ? 2 : 3;
  if (!root_present || use.size() < 2) {
    *source = InitialCamera::kTorsoPoints;
    std::vector<int> all = sh.torso_slots;
    all.insert(all.end(), sh.fallback_slots.begin(), sh.fallback_slots.end());
    use = present(all);
  }
  if (use.size() < needed) return false;
  FrameProblem fit(sh, frame, use, false);
  // Scale guess: root-relative spread in 3D (reference pose) over its spread in 2D.
  fit.kinematics().Update(fit.theta.data());
  Vec2 centre = root_present ? Vec2(Feature(p, frame, sh.root_slot)[0], Feature(p, frame, sh.root_slot)[1]) : Vec2(0.0);
  if (!root_present) {
    for (int s : use) centre += Vec2(Feature(p, frame, s)[0], Feature(p, frame, s)[1]) / double(use.size());
  }
  double spread3 = 0.0, spread2 = 0.0;
  for (size_t i = 0; i < use.size(); ++i) {
    spread3 += glm::dot(fit.kinematics().position(i), fit.kinematics().position(i));
    const Vec2 d = Vec2(Feature(p, frame, use[i])[0], Feature(p, frame, use[i])[1]) - centre;
    spread2 += glm::dot(d, d);
  }
  double gamma0 = spread2 > 1e-12 ? std::sqrt(spread3 / spread2) : 1.0;
  // Points that all sit on the root in the reference pose (spread3 = 0) give no scale: a start
  // at gamma 0 would project to infinity. Keep it to a range a real camera can have.
  gamma0 = std::isfinite(gamma0) ? std::clamp(gamma0, 1e-3, 1e6) : 1.0;
  if (std::isfinite(sh.options.focal_length)) {
    // Perspective: start with every point well in front (s = gamma - c_z / f > 0).
    double reach = 0.0;
    for (size_t i = 0; i < use.size(); ++i) reach = std::max(reach, glm::length(fit.kinematics().position(i)));
    gamma0 = std::max(gamma0, 2.0 * reach / sh.options.focal_length);
  }
  // All features at the reference pose, to choose between the candidates.
  std::vector<int> everything(p.points.size());
  for (size_t s = 0; s < everything.size(); ++s) everything[s] = static_cast<int>(s);
  FrameProblem judge(sh, frame, everything, false);
  double best = INFINITY;
  for (int yaw = 0; yaw < kCameraStarts; ++yaw) {
    Camera start;
    start.rotation = Vec3(0.0, yaw * 2.0 * kPi / kCameraStarts, 0.0);
    start.gamma = gamma0;
    start.root_image = centre;
    fit.SetCamera(start);
    int iterations = 0;
    bool converged = false;
    if (!fit.DenseSolve(false, true, &iterations, &converged)) continue;
    judge.SetCamera(fit.GetCamera());
    if (!judge.AllInFront()) continue;  // a camera that sees a feature from behind is no start
    const double value = judge.PackedObjective(false);
    if (value < best) {
      best = value;
      *out = fit.GetCamera();
    }
  }
  return std::isfinite(best);
}

// Camera halfway (by fraction t) between two cameras.
Camera Interpolate(const Camera& a, const Camera& b, double t) {
  Camera c;
  c.rotation = QuatLog(Slerp(QuatExp(a.rotation), QuatExp(b.rotation), t));
  c.gamma = (1.0 - t) * a.gamma + t * b.gamma;
  c.root_image = (1.0 - t) * a.root_image + t * b.root_image;
  return c;
}

// Fills the frames without a value (has[f] false) from the nearest frames
// that have one (interpolating between two, copying at the ends).
void FillCameras(std::vector<Camera>* cams, std::vector<char>* has) {
  const int n = static_cast<int>(cams->size());
  std::vector<int> known;
  for (int f = 0; f < n; ++f) {
    if ((*has)[f]) known.push_back(f);
  }
  if (known.empty()) return;
  for (int f = 0; f < n; ++f) {
    if ((*has)[f]) continue;
    auto it = std::lower_bound(known.begin(), known.end(), f);
    if (it == known.begin()) {
      (*cams)[f] = (*cams)[*it];
    } else if (it == known.end()) {
      (*cams)[f] = (*cams)[known.back()];
    } else {
      const int b = *it, a = *(it - 1);
      (*cams)[f] = Interpolate((*cams)[a], (*cams)[b], double(f - a) / double(b - a));
    }
  }
}

bool UseDenseSolver(const PoseSolverOptions& o) {
  return o.backend == SolverBackend::kDenseLm || o.backend == SolverBackend::kTinySolver ||
         (o.backend == SolverBackend::kAuto && o.lower_bounds.empty() && o.upper_bounds.empty());
}

void SolveFrame(const Shared& sh, int frame, const Camera& initial, const std::vector<double>* warm_theta,
                FrameResult* r) {
  const auto start = Clock::now();
  std::vector<int> all(sh.problem.points.size());
  for (size_t s = 0; s < all.size(); ++s) all[s] = static_cast<int>(s);
  FrameProblem fp(sh, frame, all, true);
  fp.SetCamera(initial);
  r->initial_camera_value = initial;
  r->initial_error = fp.Eq13();
  if (warm_theta) fp.theta = *warm_theta;
  if (!fp.root_present()) r->flags |= kRootImageEstimated;
  const PoseSolverOptions& o = sh.options;
  bool converged = false, limited = false, failed = false;
  auto account = [&](const ceres::Solver::Summary& s) {
    r->iterations += std::max(0, static_cast<int>(s.iterations.size()) - 1);
    converged = s.termination_type == ceres::CONVERGENCE;
    limited |= s.termination_type == ceres::NO_CONVERGENCE;
    failed |= !s.IsSolutionUsable();
  };
  if (UseDenseSolver(o)) {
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

}  // namespace

int SolverDofCount(const Skeleton& skeleton) {
  const DofMap& m = skeleton.dof_map();
  return m.num_dofs() - (m.root_translation() ? 3 : 0);
}

std::string PoseSolverOptions::Validate(int num_dofs) const {
  auto bad = [](const char* field, const std::string& what) {
    return std::string("PoseSolverOptions.") + field + ": " + what;
  };
  if (!(prior_weight >= 0.0) || !std::isfinite(prior_weight)) return bad("prior_weight", "must be a finite number >= 0");
  if (loss != RobustLoss::kNone && (!(loss_scale > 0.0) || !std::isfinite(loss_scale))) {
    return bad("loss_scale", "must be > 0 (normalised image units) for a robust loss");
  }
  if (!(focal_length >= 1e-3) || (std::isfinite(focal_length) && focal_length > 1e6)) {
    return bad("focal_length", "must be in [1e-3, 1e6] (normalised units) or infinity (weak perspective)");
  }
  if (max_rounds < 1) return bad("max_rounds", "must be >= 1");
  if (max_iterations < 1) return bad("max_iterations", "must be >= 1");
  if (!(round_tolerance >= 0.0)) return bad("round_tolerance", "must be >= 0");
  if (!(function_tolerance >= 0.0) || !(gradient_tolerance >= 0.0) || !(parameter_tolerance >= 0.0)) {
    return bad("function_tolerance/gradient_tolerance/parameter_tolerance", "must be >= 0");
  }
  if (num_threads < 0) return bad("num_threads", "must be >= 0 (0 = all cores)");
  if (warm_start_chunk < 1) return bad("warm_start_chunk", "must be >= 1");
  if (estimate_focal_length && (!(focal_search_min >= 1e-3) || !(focal_search_min <= 1e6))) {
    return bad("focal_search_min", "must be a number in [1e-3, 1e6] (normalised units)");
  }
  for (const auto* b : {&lower_bounds, &upper_bounds}) {
    if (!b->empty() && static_cast<int>(b->size()) != num_dofs) {
      return bad(b == &lower_bounds ? "lower_bounds" : "upper_bounds",
                 "must be empty or have one value per solver DOF (" + std::to_string(num_dofs) + ")");
    }
  }
  if (lower_bounds.empty() != upper_bounds.empty()) return bad("lower_bounds", "give both bounds or neither");
  if ((backend == SolverBackend::kTinySolver || backend == SolverBackend::kDenseLm) &&
      (!lower_bounds.empty() || !upper_bounds.empty())) {
    return bad("backend", "the dense backends ('lm', 'tiny') have no bounds; use kAuto or kCeresProblem with bounds");
  }
  for (size_t k = 0; k < lower_bounds.size(); ++k) {
    if (std::isnan(lower_bounds[k]) || std::isnan(upper_bounds[k]) || !(lower_bounds[k] <= 0.0) ||
        !(upper_bounds[k] >= 0.0)) {
      return bad("lower_bounds", "DOF " + std::to_string(k) +
                                     ": bounds must satisfy lower <= 0 <= upper (the reference pose is feasible)");
    }
  }
  return "";
}

// A starting correction beyond this (rad per DOF) is no pose: a rotation vector repeats every 2 pi.
constexpr double kMaxThetaRadians = 100.0;

std::string PoseProblem::Validate() const {
  if (!skeleton) return "PoseProblem.skeleton: is null";
  const int nj = skeleton->num_joints();
  const size_t np = points.size();
  if (num_frames < 1) return "PoseProblem.num_frames: must be >= 1";
  if (np == 0) return "PoseProblem.points: no feature points";
  for (size_t i = 0; i < np; ++i) {
    if (points[i] < 0 || points[i] >= skeleton->num_points()) {
      return "PoseProblem.points[" + std::to_string(i) + "]: not a point of the skeleton";
    }
    for (size_t k = 0; k < i; ++k) {
      if (points[k] == points[i]) return "PoseProblem.points: '" + skeleton->point_name(points[i]) + "' is listed twice";
    }
  }
  if (reference.size() != static_cast<size_t>(num_frames) * nj) {
    return "PoseProblem.reference: expected frames x joints = " + std::to_string(num_frames) + " x " +
           std::to_string(nj) + " rotations, got " + std::to_string(reference.size());
  }
  if (features.size() != static_cast<size_t>(num_frames) * np * 2) {
    return "PoseProblem.features: expected frames x points x 2 values";
  }
  if (weights.size() != static_cast<size_t>(num_frames) * np) return "PoseProblem.weights: expected frames x points values";
  if (!initial_theta.empty()) {
    const size_t n = static_cast<size_t>(SolverDofCount(*skeleton));
    if (initial_theta.size() != static_cast<size_t>(num_frames) * n) {
      return "PoseProblem.initial_theta: expected none or frames x solver DOF = " + std::to_string(num_frames) +
             " x " + std::to_string(n) + " values";
    }
    for (size_t i = 0; i < initial_theta.size(); ++i) {
      if (!std::isfinite(initial_theta[i]) || std::abs(initial_theta[i]) > kMaxThetaRadians) {
        return "PoseProblem.initial_theta[frame " + std::to_string(i / n) + "]: not a finite angle of at most " +
               std::to_string(static_cast<int>(kMaxThetaRadians)) + " rad";
      }
    }
  }
  if (!initial_cameras.empty()) {
    if (initial_cameras.size() != static_cast<size_t>(num_frames)) {
      return "PoseProblem.initial_cameras: expected none or one per frame (" + std::to_string(num_frames) + ")";
    }
    for (int f = 0; f < num_frames; ++f) {
      const Camera& c = initial_cameras[f];
      if (!std::isfinite(c.rotation.x) || !std::isfinite(c.rotation.y) || !std::isfinite(c.rotation.z) ||
          !std::isfinite(c.root_image.x) || !std::isfinite(c.root_image.y) || !(c.gamma > 0.0) ||
          !std::isfinite(c.gamma) || c.gamma < 1e-6 || c.gamma > 1e6 || std::abs(c.root_image.x) > 1e3 ||
          std::abs(c.root_image.y) > 1e3 || glm::length(c.rotation) > 1e3) {
        return "PoseProblem.initial_cameras[frame " + std::to_string(f) +
               "]: needs a rotation and a root image within 1000 and a gamma in [1e-6, 1e6]";
      }
    }
  }
  for (size_t i = 0; i < reference.size(); ++i) {
    const Quat& q = reference[i];
    const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    if (!std::isfinite(n) || std::abs(n - 1.0) > 1e-6) {
      return "PoseProblem.reference[frame " + std::to_string(i / nj) + ", joint '" + skeleton->joint_name(i % nj) +
             "']: not a unit quaternion";
    }
  }
  bool any = false;
  for (int f = 0; f < num_frames; ++f) {
    for (size_t s = 0; s < np; ++s) {
      const double w = weights[f * np + s];
      const std::string where = "[frame " + std::to_string(f) + ", point '" + skeleton->point_name(points[s]) + "']";
      if (!(w >= 0.0) || !(w <= 1e6)) return "PoseProblem.weights" + where + ": must be in [0, 1e6]";
      if (w > 0.0) {
        any = true;
        const double u = features[(f * np + s) * 2], v = features[(f * np + s) * 2 + 1];
        if (!std::isfinite(u) || !std::isfinite(v)) {
          return "PoseProblem.features" + where + ": not finite (give weight 0 for a missing feature)";
        }
        if (std::abs(u) > 1e3 || std::abs(v) > 1e3) {
          return "PoseProblem.features" + where + ": |u| or |v| > 1000; features are normalised image "
                 "coordinates (the longer side spans [-1, 1]), not pixels";
        }
      }
    }
  }
  if (!any) return "PoseProblem.weights: every feature of every frame is missing";
  return "";
}

std::string PoseSolverSummary::BriefReport() const {
  std::ostringstream s;
  s << "PoseSolver: " << num_frames << " frames, " << num_converged << " converged, " << num_flagged
    << " flagged; eq. 13 error min " << error_min << " max " << error_max << " mean " << error_mean << "; "
    << total_seconds * 1e3 << " ms on " << num_threads << " thread" << (num_threads == 1 ? "" : "s")
    << "; focal length " << (std::isinf(focal_length) ? std::string("inf (weak perspective)") : std::to_string(focal_length));
  return s.str();
}

namespace {

// Solves all frames with options.focal_length (inputs already validated).
std::vector<FrameResult> SolveAll(const PoseSolverOptions& options, const PoseProblem& problem,
                                  PoseSolverSummary* summary) {
  const int num_dofs = SolverDofCount(*problem.skeleton);
  const auto start = Clock::now();
  Shared sh{options, problem, std::make_shared<const Skeleton>(WithoutRootTranslation(*problem.skeleton)),
            num_dofs, -1, {}, {}};
  const Skeleton& skel = *problem.skeleton;
  auto slot_of = [&](int point) {
    auto it = std::find(problem.points.begin(), problem.points.end(), point);
    return it == problem.points.end() ? -1 : static_cast<int>(it - problem.points.begin());
  };
  sh.root_slot = slot_of(0);
  auto slot_named = [&](const char* name) {
    const int p = skel.FindPoint(name);
    return p < 0 ? -1 : slot_of(p);
  };
  if (sh.root_slot >= 0) sh.torso_slots.push_back(sh.root_slot);
  for (const char* hip : {"LeftUpLeg", "RightUpLeg"}) {
    if (int s = slot_named(hip); s >= 0) sh.torso_slots.push_back(s);
  }
  for (const char* t : {"Spine", "Spine1", "Neck", "LeftArm", "RightArm", "LeftShoulder", "RightShoulder", "Neck1",
                        "Head"}) {
    if (int s = slot_named(t); s >= 0) sh.fallback_slots.push_back(s);
  }
  if (sh.torso_slots.size() < 3 && sh.fallback_slots.empty()) {
    // Not a CMU-named skeleton: the torso is the feature points nearest the root in the rest pose.
    const auto rest = skel.RestPositions();
    std::vector<std::pair<double, int>> by_distance;
    for (size_t s = 0; s < problem.points.size(); ++s) {
      if (static_cast<int>(s) == sh.root_slot) continue;
      by_distance.push_back({glm::length(rest[problem.points[s]] - rest[0]), static_cast<int>(s)});
    }
    std::sort(by_distance.begin(), by_distance.end());
    for (const auto& [d, s] : by_distance) {
      if (d < 0.01) continue;
      (sh.torso_slots.size() < 3 ? sh.torso_slots : sh.fallback_slots).push_back(s);
      if (sh.fallback_slots.size() >= 4) break;
    }
  }

  const int nf = problem.num_frames;
  const int threads = std::min(internal::ResolveThreads(options.num_threads), nf);
  auto parallel = [&](int count, const std::function<void(int)>& body) {
    internal::ParallelFor(count, threads, body);
  };

  // 1. Initial cameras (paper 5.3), then fallbacks from the nearest frames.
  std::vector<FrameResult> results(nf);
  std::vector<Camera> cameras(nf);
  std::vector<char> has_camera(nf, 0), enough(nf, 0);
  const bool given = !problem.initial_cameras.empty();
  parallel(nf, [&](int f) {
    enough[f] = EnoughFeatures(sh, f);
    if (!enough[f]) return;
    if (given) {
      cameras[f] = problem.initial_cameras[f];
      has_camera[f] = 1;
      results[f].initial_camera = InitialCamera::kGiven;
      return;
    }
    InitialCamera source;
    if (InitialCameraOf(sh, f, &cameras[f], &source)) {
      has_camera[f] = 1;
      results[f].initial_camera = source;
    }
  });
  std::vector<char> has_initial = has_camera;
  FillCameras(&cameras, &has_initial);
  for (int f = 0; f < nf; ++f) {
    if (enough[f] && !has_camera[f]) {
      results[f].initial_camera = InitialCamera::kNeighbourFrame;
      results[f].flags |= kCameraFallback;
    } else if (results[f].initial_camera == InitialCamera::kTorsoPoints) {
      results[f].flags |= kCameraFallback;
    }
  }
  const bool any_camera = std::any_of(has_camera.begin(), has_camera.end(), [](char c) { return c != 0; });
  if (!any_camera) {
    throw InvalidArgument("PoseProblem: no frame could initialise the camera: each lacks the torso features "
                          "(pelvis and hips, or three torso points) or has no camera that sees every feature "
                          "from the front (check focal_length)");
  }

  // 2. Solve the frames: independently, or in fixed chunks when warm-starting
  // (the result never depends on the number of threads).
  const int chunk = options.warm_start ? options.warm_start_chunk : 1;
  const int num_chunks = (nf + chunk - 1) / chunk;
  parallel(num_chunks, [&](int c) {
    const std::vector<double>* warm = nullptr;
    Camera previous_camera;
    bool have_previous = false;
    std::vector<double> given;
    for (int f = c * chunk; f < std::min(nf, (c + 1) * chunk); ++f) {
      FrameResult& r = results[f];
      if (!enough[f]) continue;
      const Camera init = (options.warm_start && have_previous) ? previous_camera : cameras[f];
      if (!problem.initial_theta.empty() && !(options.warm_start && have_previous)) {
        given.assign(problem.initial_theta.begin() + static_cast<size_t>(f) * num_dofs,
                     problem.initial_theta.begin() + static_cast<size_t>(f + 1) * num_dofs);
        warm = &given;
      }
      SolveFrame(sh, f, init, warm, &r);
      if (!(r.flags & kSolverFailure)) {
        warm = &r.theta;
        previous_camera = r.camera;
        have_previous = true;
      }
    }
  });

  // 3. Frames with too few features: reference pose, interpolated camera.
  std::vector<Camera> solved(nf);
  std::vector<char> has_solved(nf, 0);
  for (int f = 0; f < nf; ++f) {
    if (enough[f]) solved[f] = results[f].camera, has_solved[f] = 1;
  }
  FillCameras(&solved, &has_solved);
  const int nj = skel.num_joints();
  for (int f = 0; f < nf; ++f) {
    FrameResult& r = results[f];
    if (!enough[f]) {
      r.flags |= kTooFewFeatures;
      r.theta.assign(num_dofs, 0.0);
      r.camera = r.initial_camera_value = solved[f];
      r.error = r.initial_error = FrameError(sh, f, r.theta, r.camera);
    }
    const Quat base = problem.reference[static_cast<size_t>(f) * nj];
    const DofMap& dm = sh.solver_skeleton->dof_map();
    r.root_rotation = dm.joint_dofs(0) > 0 ? base * QuatExp(dm.JointIncrement(0, r.theta.data())) : base;
  }

  if (summary) {
    *summary = PoseSolverSummary();
    summary->num_frames = nf;
    summary->num_threads = threads;
    double sum = 0.0;
    int n = 0;
    for (const FrameResult& r : results) {
      if (r.flags & kConverged) ++summary->num_converged;
      if (r.flags & (kTooFewFeatures | kSolverFailure)) {
        ++summary->num_flagged;
        continue;
      }
      summary->error_min = n == 0 ? r.error : std::min(summary->error_min, r.error);
      summary->error_max = n == 0 ? r.error : std::max(summary->error_max, r.error);
      sum += r.error;
      ++n;
    }
    summary->error_mean = n ? sum / n : 0.0;
    summary->total_seconds = Seconds(start, Clock::now());
    summary->focal_length = options.focal_length;
  }
  return results;
}

}  // namespace

std::vector<FrameResult> SolvePoses(const PoseSolverOptions& options, const PoseProblem& problem,
                                    PoseSolverSummary* summary) {
  if (std::string e = problem.Validate(); !e.empty()) throw InvalidArgument(e);
  const int num_dofs = SolverDofCount(*problem.skeleton);
  if (num_dofs == 0) {
    throw InvalidArgument("PoseProblem.skeleton: its DOF map has no rotational DOF, so there is no pose to "
                          "solve for; give joints axes (DofMap)");
  }
  if (std::string e = options.Validate(num_dofs); !e.empty()) throw InvalidArgument(e);
  // The cameras' rotation vectors on the short arc, |r| <= pi (the solver's parameters may
  // wind round: the same rotation, another vector).
  auto short_arc = [](std::vector<FrameResult> results) {
    for (FrameResult& r : results) {
      r.camera.rotation = QuatLog(QuatExp(r.camera.rotation));
      r.initial_camera_value.rotation = QuatLog(QuatExp(r.initial_camera_value.rotation));
    }
    return results;
  };
  if (!options.estimate_focal_length) return short_arc(SolveAll(options, problem, summary));
  const auto start = Clock::now();
  PoseSolverOptions used = options;
  const auto solve_all = [](const PoseSolverOptions& o, const PoseProblem& p) {
    return SolveAll(o, p, nullptr);
  };
  used.focal_length = internal::EstimateFocalLength(options, problem, solve_all);
  auto results = short_arc(SolveAll(used, problem, summary));
  if (summary) summary->total_seconds = Seconds(start, Clock::now());
  return results;
}

}  // namespace motionrecon
