#include "camera_fit.h"

#include <algorithm>
#include <cmath>

#include "motionrecon/forward_kinematics.h"
#include "robust_residual.h"

namespace motionrecon::internal {

namespace {

// R = exp(r), formed as FrameKinematics::CameraRotation forms it (so that both backends'
// projections agree to the bit); with `jl` also Jl(r) = Jr(-r).
Mat3 CameraMatrix(const Vec3& r, Mat3* jl) {
  double a, b;
  const Quat q = QuatExp(-r, &a, &b);
  if (jl) *jl = RightJacobian(-r, a, b);
  return glm::mat3_cast(glm::conjugate(q));
}

}  // namespace

CameraFit::CameraFit(const Shared& sh, int frame, const std::vector<int>& slots, const Vec3* positions)
    : o_(sh.options) {
  const PoseProblem& p = sh.problem;
  root_present_ = sh.root_slot >= 0 && Weight(p, frame, sh.root_slot) > 0.0;
  if (root_present_)
    root_image_ = Vec2(Feature(p, frame, sh.root_slot)[0], Feature(p, frame, sh.root_slot)[1]);
  for (size_t i = 0; i < slots.size(); ++i) {
    const int s = slots[i];
    if (s == sh.root_slot || Weight(p, frame, s) <= 0.0) continue;
    points_.push_back(positions[i]);
    observed_.emplace_back(Feature(p, frame, s)[0], Feature(p, frame, s)[1]);
    weights_.push_back(Weight(p, frame, s));
  }
}

void CameraFit::Pack(const Camera& camera, double* x) const {
  x[0] = camera.rotation.x, x[1] = camera.rotation.y, x[2] = camera.rotation.z;
  x[3] = camera.gamma;
  if (!root_present_) x[4] = camera.root_image.x, x[5] = camera.root_image.y;
}

Camera CameraFit::Unpack(const double* x) const {
  Camera c;
  c.rotation = Vec3(x[0], x[1], x[2]);
  c.gamma = x[3];
  c.root_image = root_present_ ? root_image_ : Vec2(x[4], x[5]);
  return c;
}

bool CameraFit::Evaluate(const double* x, double* residuals, double* jacobian) const {
  const Camera cam = Unpack(x);
  Mat3 jl(1.0);
  const Mat3 rotation = CameraMatrix(cam.rotation, jacobian ? &jl : nullptr);
  const int np = NumParameters();
  ProjectionJacobians pj;
  for (size_t t = 0; t < points_.size(); ++t) {
    Vec2 u;
    if (!ProjectWith(rotation, jl, cam, o_.focal_length, points_[t], &u, jacobian ? &pj : nullptr))
      return false;
    const double r[2] = {observed_[t].x - u.x, observed_[t].y - u.y};
    const RobustResidual term(o_, weights_[t], r);
    residuals[2 * t] = term.residual(0);
    residuals[2 * t + 1] = term.residual(1);
    if (!jacobian) continue;
    double* row0 = jacobian + 2 * t * static_cast<size_t>(np);
    double* row1 = row0 + np;
    for (int k = 0; k < 3; ++k) term.Column(-pj.d_rotation[0][k], -pj.d_rotation[1][k], &row0[k], &row1[k]);
    term.Column(-pj.d_gamma[0], -pj.d_gamma[1], &row0[3], &row1[3]);
    if (!root_present_) {
      term.Column(-1.0, 0.0, &row0[4], &row1[4]);
      term.Column(0.0, -1.0, &row0[5], &row1[5]);
    }
  }
  return true;
}

bool CameraFit::AllInFront(const Camera& camera) const {
  const Mat3 rotation = CameraMatrix(camera.rotation, nullptr);
  for (const Vec3& p : points_) {
    Vec2 u;
    if (!ProjectWith(rotation, rotation, camera, o_.focal_length, p, &u, nullptr)) return false;
  }
  return true;
}

double CameraFit::Objective(const Camera& camera) const {
  std::vector<double> x(NumParameters()), r(NumResiduals());
  Pack(camera, x.data());
  if (!Evaluate(x.data(), r.data(), nullptr)) return INFINITY;
  double sum = 0.0;
  for (double v : r) sum += v * v;
  return 0.5 * sum;
}

double CameraFit::Eq13(const Camera& camera) const {
  const Mat3 rotation = CameraMatrix(camera.rotation, nullptr);
  double e = 0.0;
  for (size_t t = 0; t < points_.size(); ++t) {
    Vec2 u;
    if (!ProjectWith(rotation, rotation, camera, o_.focal_length, points_[t], &u, nullptr)) return INFINITY;
    const Vec2 d = observed_[t] - u;
    e += d.x * d.x + d.y * d.y;
  }
  return e;
}

bool CameraFit::Solve(Camera* camera, int* iterations, bool* converged) const {
  if (points_.empty()) return true;
  // The solver does not check that its start can be evaluated: a start with a feature
  // behind the camera is a failure, not a convergence (as DenseSolve).
  if (!AllInFront(*camera)) {
    *converged = false;
    return false;
  }
  double x[6], prior[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  Pack(*camera, x);
  DampedLeastSquaresOptions lo;
  lo.max_iterations = o_.max_iterations;
  lo.gradient_tolerance = o_.gradient_tolerance;
  lo.parameter_tolerance = o_.parameter_tolerance;
  lo.function_tolerance = o_.function_tolerance;
  thread_local DampedLeastSquaresWorkspace workspace;
  const DampedLeastSquaresSummary summary = SolveDampedLeastSquares(*this, prior, nullptr, lo, x, &workspace);
  if (summary.status == DampedLeastSquaresSummary::kInvalidStart ||
      summary.status == DampedLeastSquaresSummary::kNumericalFailure) {
    *converged = false;
    return false;
  }
  *camera = Unpack(x);
  *iterations += std::max(0, summary.iterations);
  *converged = summary.status != DampedLeastSquaresSummary::kMaxIterations;
  return std::isfinite(summary.final_cost) && summary.final_cost >= 0.0;
}

void FramePointPositions(const Shared& sh, int frame, const double* theta, std::vector<Vec3>* positions) {
  const PoseProblem& p = sh.problem;
  const size_t nj = static_cast<size_t>(p.skeleton->num_joints());
  thread_local std::vector<Quat> base;
  base.assign(p.reference.begin() + frame * nj, p.reference.begin() + (frame + 1) * nj);
  FkWorkspace ws(*sh.solver_skeleton);
  PoseWithDofs(*sh.solver_skeleton, Vec3(0.0), base.data(), theta, &ws);
  positions->resize(p.points.size());
  for (size_t s = 0; s < p.points.size(); ++s) (*positions)[s] = ws.positions[p.points[s]];
}

}  // namespace motionrecon::internal
