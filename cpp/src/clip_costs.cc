#include "motionrecon/clip_costs.h"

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
  if (!(scale >= 0.0) || !std::isfinite(scale)) throw InvalidArgument("SecondDifferenceCost: scale must be >= 0");
  set_num_residuals(dim);
  for (int i = 0; i < 3; ++i) mutable_parameter_block_sizes()->push_back(dim);
}

bool SecondDifferenceCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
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
  if (jacobians[1]) Store(-(InverseRightJacobian(v2) + InverseLeftJacobian(v1)) * jl(1), scale_, jacobians[1]);
  if (jacobians[2]) Store(InverseLeftJacobian(v2) * jl(2), scale_, jacobians[2]);
  return true;
}

ContactCost::ContactCost(FrameKinematics* kinematics, int point, double height, double scale)
    : kin_(kinematics), point_(point), height_(height), scale_(scale) {
  if (point < 0 || point >= kinematics->num_points()) throw InvalidArgument("ContactCost: point out of range");
  if (!(scale >= 0.0) || !std::isfinite(scale) || !std::isfinite(height)) {
    throw InvalidArgument("ContactCost: scale must be >= 0 and height finite");
  }
  set_num_residuals(3);
  auto* sizes = mutable_parameter_block_sizes();
  sizes->push_back(kinematics->num_dofs());
  sizes->push_back(3);
  sizes->push_back(2);
}

bool ContactCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  kin_->Update(parameters[0]);
  const Vec3& p = kin_->position(point_);
  const double* root = parameters[1];
  const double* anchor = parameters[2];
  residuals[0] = scale_ * (root[0] + p.x - anchor[0]);
  residuals[1] = scale_ * (root[1] + p.y - height_);
  residuals[2] = scale_ * (root[2] + p.z - anchor[1]);
  if (jacobians == nullptr) return true;
  const int n = kin_->num_dofs();
  if (jacobians[0]) {
    const double* jp = kin_->jacobian(point_);
    for (int i = 0; i < 3 * n; ++i) jacobians[0][i] = scale_ * jp[i];
  }
  if (jacobians[1]) {
    std::fill(jacobians[1], jacobians[1] + 9, 0.0);
    for (int i = 0; i < 3; ++i) jacobians[1][i * 3 + i] = scale_;
  }
  if (jacobians[2]) {
    std::fill(jacobians[2], jacobians[2] + 6, 0.0);
    jacobians[2][0] = -scale_;  // row 0, anchor x
    jacobians[2][5] = -scale_;  // row 2, anchor z
  }
  return true;
}

}  // namespace motionrecon
