#include "clip_costs.h"

#include <algorithm>
#include <cmath>

#include "motionrecon/status.h"

namespace motionrecon {
namespace {

// Row-major 3 x 3 out = m (GLM is column-major: m[col][row]).
void Store(const Mat3& m, double scale, double* out) {
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) out[row * 3 + col] = scale * m[col][row];
  }
}

Mat3 LeftJacobian(const Vec3& phi) { return RightJacobian(-phi); }
Mat3 InverseLeftJacobian(const Vec3& phi) { return InverseRightJacobian(-phi); }

Quat Rotation(const double* r) { return QuatExp(Vec3(r[0], r[1], r[2])); }

}  // namespace

Mat3 InverseRightJacobian(const Vec3& phi) {
  // I + 1/2 [phi]x + c [phi]x^2 with c = 1/t^2 - (1 + cos t) / (2 t sin t).
  const double t2 = glm::dot(phi, phi);
  double c;
  if (t2 < 1e-6) {
    c = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0;
  } else {
    const double t = std::sqrt(t2);
    c = 1.0 / t2 - (1.0 + std::cos(t)) / (2.0 * t * std::sin(t));
  }
  const Mat3 s = Skew(phi);
  return Mat3(1.0) + 0.5 * s + c * (s * s);
}

SecondDifferenceCost::SecondDifferenceCost(int dim, double scale) : dim_(dim), scale_(scale) {
  if (dim < 1) throw InvalidArgument("SecondDifferenceCost: dim must be >= 1");
  if (!(scale >= 0.0) || !std::isfinite(scale))
    throw InvalidArgument("SecondDifferenceCost: scale must be >= 0");
  set_num_residuals(dim);
  for (int i = 0; i < 3; ++i) mutable_parameter_block_sizes()->push_back(dim);
}

bool SecondDifferenceCost::Evaluate(double const* const* parameters, double* residuals,
                                    double** jacobians) const {
  for (int i = 0; i < dim_; ++i) {
    residuals[i] = scale_ * (parameters[2][i] - 2.0 * parameters[1][i] + parameters[0][i]);
  }
  if (jacobians == nullptr) return true;
  const double coef[3] = {scale_, -2.0 * scale_, scale_};
  for (int b = 0; b < 3; ++b) {
    if (jacobians[b] == nullptr) continue;
    std::fill(jacobians[b], jacobians[b] + dim_ * dim_, 0.0);
    for (int i = 0; i < dim_; ++i) jacobians[b][i * dim_ + i] = coef[b];
  }
  return true;
}

RotationSecondDifferenceCost::RotationSecondDifferenceCost(double scale) : scale_(scale) {
  if (!(scale >= 0.0) || !std::isfinite(scale)) {
    throw InvalidArgument("RotationSecondDifferenceCost: scale must be >= 0");
  }
  set_num_residuals(3);
  for (int i = 0; i < 3; ++i) mutable_parameter_block_sizes()->push_back(3);
}

bool RotationSecondDifferenceCost::Evaluate(double const* const* parameters, double* residuals,
                                            double** jacobians) const {
  const Quat q0 = Rotation(parameters[0]), q1 = Rotation(parameters[1]), q2 = Rotation(parameters[2]);
  // v1 = log(R1 R0^T), v2 = log(R2 R1^T) (QuatLog is on the short arc).
  const Vec3 v1 = QuatLog(q1 * glm::conjugate(q0));
  const Vec3 v2 = QuatLog(q2 * glm::conjugate(q1));
  const Vec3 res = scale_ * (v2 - v1);
  residuals[0] = res.x, residuals[1] = res.y, residuals[2] = res.z;
  if (jacobians == nullptr) return true;
  // exp(r + d) = exp(Jl(r) d) exp(r). For v = log(Rb Ra^T):
  //   dv/drb = Jl^-1(v) Jl(rb),   dv/dra = -Jr^-1(v) Jl(ra).
  auto jl = [&](int b) { return LeftJacobian(Vec3(parameters[b][0], parameters[b][1], parameters[b][2])); };
  if (jacobians[0]) Store(InverseRightJacobian(v1) * jl(0), scale_, jacobians[0]);
  if (jacobians[1])
    Store(-(InverseRightJacobian(v2) + InverseLeftJacobian(v1)) * jl(1), scale_, jacobians[1]);
  if (jacobians[2]) Store(InverseLeftJacobian(v2) * jl(2), scale_, jacobians[2]);
  return true;
}

JointBlocks JointBlocks::Above(const Skeleton& skeleton, int point, const double* theta) {
  JointBlocks b;
  b.theta = theta;
  const DofMap& dm = skeleton.dof_map();
  for (int a = skeleton.FirstMovingJoint(point); a >= 0; a = skeleton.parent(a)) {
    if (dm.joint_dofs(a) == 0) continue;
    b.offsets.push_back(dm.joint_offset(a));
    b.sizes.push_back(dm.joint_dofs(a));
  }
  return b;
}

void JointBlocks::Gather(double const* const* parameters, int num_dofs, double* full) const {
  std::copy(theta, theta + num_dofs, full);
  for (size_t b = 0; b < offsets.size(); ++b)
    std::copy(parameters[b], parameters[b] + sizes[b], full + offsets[b]);
}

namespace {

// Scratch for a gathered theta (no allocation per evaluation; one per thread).
double* Scratch(int n) {
  thread_local std::vector<double> buffer;
  if (static_cast<int>(buffer.size()) < n) buffer.resize(n);
  return buffer.data();
}

// out (rows x size, row-major) = scale * rows x 3 matrix m times the columns
// [offset, offset + size) of the 3 x N point Jacobian jp.
void ChainColumns(const double (*m)[3], int rows, const double* jp, int n, int offset, int size, double scale,
                  double* out) {
  for (int r = 0; r < rows; ++r) {
    for (int k = 0; k < size; ++k) {
      const int c = offset + k;
      out[r * size + k] = scale * (m[r][0] * jp[c] + m[r][1] * jp[n + c] + m[r][2] * jp[2 * n + c]);
    }
  }
}

}  // namespace

void JointBlocks::Update(double const* const* parameters, FrameKinematics* kinematics) const {
  const int n = kinematics->num_dofs();
  double* full = Scratch(n);
  Gather(parameters, n, full);
  kinematics->Update(full);
}

JointBlockFeatureCost::JointBlockFeatureCost(FrameKinematics* kinematics, JointBlocks blocks, int point,
                                             const Vec2& observed, double focal, bool free_focal,
                                             OffsetGroups* proportions)
    : kin_(kinematics),
      blocks_(std::move(blocks)),
      point_(point),
      observed_(observed),
      focal_(focal),
      free_focal_(free_focal),
      proportions_(proportions) {
  if (point < 0 || point >= kinematics->num_points())
    throw InvalidArgument("JointBlockFeatureCost: point out of range");
  set_num_residuals(2);
  auto* sizes = mutable_parameter_block_sizes();
  for (int s : blocks_.sizes) sizes->push_back(s);
  sizes->push_back(3);
  sizes->push_back(1);
  sizes->push_back(2);
  if (free_focal_) sizes->push_back(1);
  if (proportions_) sizes->push_back(proportions_->num_groups());
}

bool JointBlockFeatureCost::Evaluate(double const* const* parameters, double* residuals,
                                     double** jacobians) const {
  const int n = kin_->num_dofs();
  const int nb = static_cast<int>(blocks_.sizes.size());
  const int prop = nb + 3 + (free_focal_ ? 1 : 0);  // the proportions' block
  if (proportions_) proportions_->Apply(parameters[prop], kin_);
  blocks_.Update(parameters, kin_);
  const double* r = parameters[nb];
  Camera cam;
  cam.rotation = Vec3(r[0], r[1], r[2]);
  cam.gamma = parameters[nb + 1][0];
  cam.root_image = Vec2(parameters[nb + 2][0], parameters[nb + 2][1]);
  const bool want = jacobians != nullptr;
  const Mat3 *rot, *jl;
  kin_->CameraRotation(r, &rot, &jl);
  const double focal = !free_focal_ ? focal_ : InverseToFocal(parameters[nb + 3][0]);
  Vec2 u;
  ProjectionJacobians pj;
  if (!ProjectWith(*rot, *jl, cam, focal, kin_->position(point_), &u, want ? &pj : nullptr)) return false;
  residuals[0] = observed_.x - u.x;
  residuals[1] = observed_.y - u.y;
  if (!want) return true;
  const double* jp = kin_->jacobian(point_);
  for (int b = 0; b < nb; ++b) {
    if (jacobians[b])
      ChainColumns(pj.d_point, 2, jp, n, blocks_.offsets[b], blocks_.sizes[b], -1.0, jacobians[b]);
  }
  if (jacobians[nb]) {
    for (int row = 0; row < 2; ++row) {
      for (int k = 0; k < 3; ++k) jacobians[nb][row * 3 + k] = -pj.d_rotation[row][k];
    }
  }
  if (jacobians[nb + 1]) {
    jacobians[nb + 1][0] = -pj.d_gamma[0];
    jacobians[nb + 1][1] = -pj.d_gamma[1];
  }
  if (jacobians[nb + 2]) {
    jacobians[nb + 2][0] = -1.0;
    jacobians[nb + 2][1] = 0.0;
    jacobians[nb + 2][2] = 0.0;
    jacobians[nb + 2][3] = -1.0;
  }
  if (free_focal_ && jacobians[nb + 3]) {
    jacobians[nb + 3][0] = -pj.d_inverse_focal[0];
    jacobians[nb + 3][1] = -pj.d_inverse_focal[1];
  }
  if (proportions_ && jacobians[prop]) {
    kin_->FeatureOffsetGroupJacobian(point_, pj.d_point, proportions_->groups(), proportions_->num_groups(),
                                     jacobians[prop]);
  }
  return true;
}

ContactCost::ContactCost(FrameKinematics* kinematics, JointBlocks blocks, int point, double scale,
                         OffsetGroups* proportions)
    : kin_(kinematics), blocks_(std::move(blocks)), point_(point), scale_(scale), proportions_(proportions) {
  if (point < 0 || point >= kinematics->num_points())
    throw InvalidArgument("ContactCost: point out of range");
  if (!(scale >= 0.0) || !std::isfinite(scale)) throw InvalidArgument("ContactCost: scale must be >= 0");
  set_num_residuals(3);
  auto* sizes = mutable_parameter_block_sizes();
  for (int s : blocks_.sizes) sizes->push_back(s);
  sizes->push_back(3);
  sizes->push_back(3);
  if (proportions_) sizes->push_back(proportions_->num_groups());
}

bool ContactCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const int n = kin_->num_dofs();
  const int nb = static_cast<int>(blocks_.sizes.size());
  if (proportions_) proportions_->Apply(parameters[nb + 2], kin_);
  blocks_.Update(parameters, kin_);
  const Vec3& p = kin_->position(point_);
  const double* root = parameters[nb];
  const double* anchor = parameters[nb + 1];
  residuals[0] = scale_ * (root[0] + p.x - anchor[0]);
  residuals[1] = scale_ * (root[1] + p.y - anchor[1]);
  residuals[2] = scale_ * (root[2] + p.z - anchor[2]);
  if (jacobians == nullptr) return true;
  static constexpr double kIdentity[3][3] = {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}};
  const double* jp = kin_->jacobian(point_);
  for (int b = 0; b < nb; ++b) {
    if (jacobians[b])
      ChainColumns(kIdentity, 3, jp, n, blocks_.offsets[b], blocks_.sizes[b], scale_, jacobians[b]);
  }
  if (jacobians[nb]) {
    std::fill(jacobians[nb], jacobians[nb] + 9, 0.0);
    for (int i = 0; i < 3; ++i) jacobians[nb][i * 3 + i] = scale_;
  }
  if (jacobians[nb + 1]) {
    std::fill(jacobians[nb + 1], jacobians[nb + 1] + 9, 0.0);
    for (int i = 0; i < 3; ++i) jacobians[nb + 1][i * 3 + i] = -scale_;
  }
  if (proportions_ && jacobians[nb + 2]) {
    const int ng = proportions_->num_groups();
    std::fill(jacobians[nb + 2], jacobians[nb + 2] + 3 * ng, 0.0);
    kin_->AddOffsetGroupJacobian(point_, proportions_->groups(), ng, jacobians[nb + 2]);
    for (int i = 0; i < 3 * ng; ++i) jacobians[nb + 2][i] *= scale_;
  }
  return true;
}

namespace {

// (R^T a)_y for the camera axis a (e_x, e_y or e_z: index), and its gradient in r. R^T a is
// R's row `axis`; with exp(r + d) = exp(Jl d) R its change is R^T [a]x Jl d. GLM is
// column-major: m[col][row].
double WorldHeightOfAxis(const Mat3& rotation, const Mat3& left_jacobian, int axis, double* gradient) {
  const Mat3 rt = glm::transpose(rotation);
  if (gradient) {
    Vec3 a(0.0);
    a[axis] = 1.0;
    const Mat3 m = rt * Skew(a) * left_jacobian;
    for (int k = 0; k < 3; ++k) gradient[k] = m[k][1];
  }
  return rt[axis][1];
}

}  // namespace

double CameraRollCost::Roll(const Mat3& rotation, const Mat3& left_jacobian, double* gradient) {
  return WorldHeightOfAxis(rotation, left_jacobian, 0, gradient);
}

double CameraTiltRateCost::Tilt(const Mat3& rotation, const Mat3& left_jacobian, double* gradient) {
  return WorldHeightOfAxis(rotation, left_jacobian, 2, gradient);
}

bool CameraTiltRateCost::Evaluate(double const* const* parameters, double* residuals,
                                  double** jacobians) const {
  double value[2], grad[2][3];
  for (int i = 0; i < 2; ++i) {
    const Vec3 r(parameters[i][0], parameters[i][1], parameters[i][2]);
    value[i] = Tilt(glm::mat3_cast(QuatExp(r)), RightJacobian(-r), grad[i]);
  }
  residuals[0] = scale_ * (value[1] - value[0]);
  for (int i = 0; i < 2; ++i) {
    if (jacobians && jacobians[i]) {
      for (int k = 0; k < 3; ++k) jacobians[i][k] = (i == 0 ? -scale_ : scale_) * grad[i][k];
    }
  }
  return true;
}

bool CameraHeadingRateCost::Heading(const Mat3& rotation, const Mat3& left_jacobian, double heading[2],
                                    double jacobian[6]) {
  // v = R^T e_z and dv = R^T [e_z]x Jl dr (as WorldHeightOfAxis); h = (v_x, v_z) / n.
  const Mat3 rt = glm::transpose(rotation);
  const Vec3 v = rt[2];
  const double n = std::sqrt(v.x * v.x + v.z * v.z);
  if (!(n > 1e-9)) {
    heading[0] = heading[1] = 0.0;
    for (int i = 0; i < 6; ++i) jacobian[i] = 0.0;
    return false;
  }
  heading[0] = v.x / n;
  heading[1] = v.z / n;
  const Mat3 m = rt * Skew(Vec3(0.0, 0.0, 1.0)) * left_jacobian;  // dv/dr, m[col][row]
  // dh = (I - h h^T) / n d(v_x, v_z).
  const double p[2][2] = {{(1.0 - heading[0] * heading[0]) / n, -heading[0] * heading[1] / n},
                          {-heading[0] * heading[1] / n, (1.0 - heading[1] * heading[1]) / n}};
  for (int k = 0; k < 3; ++k) {
    const double dx = m[k][0], dz = m[k][2];
    jacobian[k] = p[0][0] * dx + p[0][1] * dz;
    jacobian[3 + k] = p[1][0] * dx + p[1][1] * dz;
  }
  return true;
}

double CameraHeadingRateCost::Residual(double scale, const double h0[2], const double dh0[6],
                                       const double h1[2], const double dh1[6], double j0[3], double j1[3]) {
  // (a x b)_y = a_z b_x - a_x b_z with a = (h0_x, 0, h0_z), b = (h1_x, 0, h1_z);
  // d/dh0 = (-h1_z, h1_x), d/dh1 = (h0_z, -h0_x); dh rows: x, then z.
  for (int k = 0; k < 3; ++k) {
    j0[k] = scale * (-h1[1] * dh0[k] + h1[0] * dh0[3 + k]);
    j1[k] = scale * (h0[1] * dh1[k] - h0[0] * dh1[3 + k]);
  }
  return scale * (h0[1] * h1[0] - h0[0] * h1[1]);
}

bool CameraHeadingRateCost::Evaluate(double const* const* parameters, double* residuals,
                                     double** jacobians) const {
  double h[2][2], dh[2][6];
  for (int i = 0; i < 2; ++i) {
    const Vec3 r(parameters[i][0], parameters[i][1], parameters[i][2]);
    Heading(glm::mat3_cast(QuatExp(r)), RightJacobian(-r), h[i], dh[i]);
  }
  double j[2][3];
  residuals[0] = Residual(scale_, h[0], dh[0], h[1], dh[1], j[0], j[1]);
  for (int i = 0; i < 2 && jacobians; ++i) {
    if (jacobians[i]) std::copy(j[i], j[i] + 3, jacobians[i]);
  }
  return true;
}

bool CameraRollCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Vec3 r(parameters[0][0], parameters[0][1], parameters[0][2]);
  const Mat3 rotation = glm::mat3_cast(QuatExp(r));
  const Mat3 jl = RightJacobian(-r);
  double g[3];
  residuals[0] = scale_ * Roll(rotation, jl, g);
  if (jacobians && jacobians[0]) {
    for (int k = 0; k < 3; ++k) jacobians[0][k] = scale_ * g[k];
  }
  return true;
}

bool AnchorHeightCost::Evaluate(double const* const* parameters, double* residuals,
                                double** jacobians) const {
  residuals[0] = scale_ * (parameters[0][1] - height_);
  if (jacobians && jacobians[0]) {
    jacobians[0][0] = 0.0;
    jacobians[0][1] = scale_;
    jacobians[0][2] = 0.0;
  }
  return true;
}

SpreadPriorCost::SpreadPriorCost(int n, double omega, const double* spread) : sqrt_omega_(std::sqrt(omega)) {
  if (n < 1 || n > 3) throw InvalidArgument("SpreadPriorCost: a joint block has 1 to 3 DOF");
  set_num_residuals(n);
  mutable_parameter_block_sizes()->push_back(n);
  double ee = 0.0;
  for (int k = 0; k < n; ++k) ee += spread[k] * spread[k];
  if (ee > 0.0) {
    const double norm = std::sqrt(ee);
    for (int k = 0; k < n; ++k) u_[k] = spread[k] / norm;
    a_ = 1.0 - 1.0 / std::sqrt(1.0 + ee);
  }
}

bool SpreadPriorCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const int n = num_residuals();
  const double* t = parameters[0];
  double ut = 0.0;
  for (int k = 0; k < n; ++k) ut += u_[k] * t[k];
  for (int k = 0; k < n; ++k) residuals[k] = sqrt_omega_ * (t[k] - a_ * ut * u_[k]);
  if (jacobians && jacobians[0]) {
    for (int r = 0; r < n; ++r) {
      for (int k = 0; k < n; ++k)
        jacobians[0][r * n + k] = sqrt_omega_ * ((r == k ? 1.0 : 0.0) - a_ * u_[r] * u_[k]);
    }
  }
  return true;
}

double SpreadPriorCost::Precision(const double* e, int n, const double* theta, double* out, double* ee) {
  double et = 0.0;
  *ee = 0.0;
  for (int k = 0; k < n; ++k) *ee += e[k] * e[k], et += e[k] * theta[k];
  double s = 0.0;
  for (int k = 0; k < n; ++k) {
    out[k] = theta[k] - e[k] * et / (1.0 + *ee);
    s += theta[k] * out[k];
  }
  return s;
}

}  // namespace motionrecon
