#include "cost_functions.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "motionrecon/clip_solver.h"
#include "motionrecon/status.h"

namespace motionrecon {

Skeleton WithoutRootTranslation(const Skeleton& skeleton) {
  const DofMap& m = skeleton.dof_map();
  std::vector<std::vector<Vec3>> axes(m.num_joints());
  for (int j = 0; j < m.num_joints(); ++j) axes[j] = m.axes(j);
  return skeleton.WithDofMap(DofMap(false, std::move(axes)));
}

FrameKinematics::FrameKinematics(SkeletonPtr skeleton, std::vector<Quat> base_rotations,
                                 std::vector<int> points)
    : skeleton_(std::move(skeleton)),
      base_(std::move(base_rotations)),
      points_(std::move(points)),
      num_dofs_(skeleton_->dof_map().num_dofs()),
      ws_(*skeleton_),
      theta_(num_dofs_, 0.0),
      positions_(points_.size()),
      jacobian_(points_.size() * 3 * num_dofs_),
      scratch_positions_(points_.size() * 3) {
  if (skeleton_->dof_map().root_translation()) {
    throw InvalidArgument("FrameKinematics: the solver's DOF map must not translate the root");
  }
  if (static_cast<int>(base_.size()) != skeleton_->num_joints()) {
    throw InvalidArgument("FrameKinematics: base_rotations must have one quaternion per joint");
  }
  for (int p : points_) {
    if (p < 0 || p >= skeleton_->num_points())
      throw InvalidArgument("FrameKinematics: point index out of range");
  }
}

void FrameKinematics::Update(const double* theta) {
  if (valid_ && std::memcmp(theta, theta_.data(), sizeof(double) * num_dofs_) == 0) return;
  PointJacobian(*skeleton_, Vec3(0.0), base_.data(), theta, points_.data(), num_points(), &ws_,
                scratch_positions_.data(), jacobian_.data());
  for (int i = 0; i < num_points(); ++i) {
    positions_[i] =
        Vec3(scratch_positions_[3 * i], scratch_positions_[3 * i + 1], scratch_positions_[3 * i + 2]);
  }
  std::copy(theta, theta + num_dofs_, theta_.begin());
  valid_ = true;
}

void FrameKinematics::SetSkeleton(SkeletonPtr skeleton, std::vector<double> log_scales) {
  if (!skeleton || skeleton->dof_map().root_translation()) {
    throw InvalidArgument("FrameKinematics::SetSkeleton: the skeleton must not translate the root");
  }
  ws_.Rebind(*skeleton);  // throws unless only the offsets differ
  skeleton_ = std::move(skeleton);
  log_scales_ = std::move(log_scales);
  valid_ = false;
}

OffsetGroups::OffsetGroups(SkeletonPtr base, std::vector<int> groups)
    : base_(std::move(base)), groups_(std::move(groups)) {
  if (!base_ || static_cast<int>(groups_.size()) != base_->num_points())
    throw InvalidArgument("OffsetGroups: one group per skeleton point");
  for (int g : groups_) num_groups_ = std::max(num_groups_, g + 1);
  if (num_groups_ == 0) throw InvalidArgument("OffsetGroups: no group");
}

void OffsetGroups::Apply(const double* log_scales, FrameKinematics* kinematics) {
  const std::vector<double>& held = kinematics->log_scales();
  if (held.size() == static_cast<size_t>(num_groups_) && std::equal(held.begin(), held.end(), log_scales))
    return;
  if (!last_ || !std::equal(last_scales_.begin(), last_scales_.end(), log_scales)) {
    const int nj = base_->num_joints(), ne = base_->num_end_sites();
    std::vector<Vec3> joints(nj), ends(ne);
    auto factor = [&](int point) { return groups_[point] >= 0 ? std::exp(log_scales[groups_[point]]) : 1.0; };
    for (int j = 0; j < nj; ++j) joints[j] = base_->offset(j) * factor(j);
    for (int e = 0; e < ne; ++e) ends[e] = base_->end_site(e).offset * factor(nj + e);
    last_ = std::make_shared<const Skeleton>(base_->WithOffsets(joints, ends));
    last_scales_.assign(log_scales, log_scales + num_groups_);
  }
  kinematics->SetSkeleton(last_, last_scales_);
}

void FrameKinematics::AddOffsetGroupJacobian(int slot, const std::vector<int>& groups, int num_groups,
                                             double* out) const {
  for (int p = points_[slot];;) {
    const int parent = skeleton_->FirstMovingJoint(p);  // (a point's parent joint)
    if (parent < 0) break;  // the root sits at the origin: its own offset is not used
    const int g = groups[p];
    if (g >= 0) {
      const Vec3 d = ws_.positions[p] - ws_.positions[parent];
      out[g] += d.x;
      out[num_groups + g] += d.y;
      out[2 * num_groups + g] += d.z;
    }
    p = parent;
  }
}

void FrameKinematics::FeatureOffsetGroupJacobian(int slot, const double (&d_point)[2][3],
                                                 const std::vector<int>& groups, int num_groups,
                                                 double* out) const {
  double dp[3 * kMaxOffsetGroups];
  std::fill(dp, dp + 3 * num_groups, 0.0);
  AddOffsetGroupJacobian(slot, groups, num_groups, dp);
  for (int row = 0; row < 2; ++row) {
    const double a = d_point[row][0], b = d_point[row][1], c = d_point[row][2];
    for (int g = 0; g < num_groups; ++g)
      out[row * num_groups + g] = -(a * dp[g] + b * dp[num_groups + g] + c * dp[2 * num_groups + g]);
  }
}

void FrameKinematics::CameraRotation(const double* r, const Mat3** rotation, const Mat3** left_jacobian) {
  if (!camera_valid_ || std::memcmp(r, camera_r_, sizeof camera_r_) != 0) {
    const Vec3 v(r[0], r[1], r[2]);
    double a, b;
    const Quat q = QuatExp(-v, &a, &b);  // Jl(r) = Jr(-r); exp(r) = conj(exp(-r))
    camera_rotation_ = glm::mat3_cast(glm::conjugate(q));
    camera_jl_ = RightJacobian(-v, a, b);
    std::copy(r, r + 3, camera_r_);
    camera_valid_ = true;
  }
  *rotation = &camera_rotation_;
  *left_jacobian = &camera_jl_;
}

FeatureCost::FeatureCost(FrameKinematics* kinematics, int point, const Vec2& observed, double focal,
                         bool root_is_unknown, const Vec2& root_image)
    : kin_(kinematics),
      point_(point),
      observed_(observed),
      focal_(focal),
      root_unknown_(root_is_unknown),
      root_image_(root_image) {
  set_num_residuals(2);
  auto* sizes = mutable_parameter_block_sizes();
  sizes->reserve(4);  // one allocation (a frame problem builds one cost per feature)
  sizes->push_back(kinematics->num_dofs());
  sizes->push_back(3);
  sizes->push_back(1);
  if (root_unknown_) sizes->push_back(2);
}

bool FeatureCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  kin_->Update(parameters[0]);
  Camera cam;
  cam.rotation = Vec3(parameters[1][0], parameters[1][1], parameters[1][2]);
  cam.gamma = parameters[2][0];
  cam.root_image = root_unknown_ ? Vec2(parameters[3][0], parameters[3][1]) : root_image_;
  const bool want = jacobians != nullptr;
  const Mat3 *r, *jl;
  kin_->CameraRotation(parameters[1], &r, &jl);
  Vec2 u;
  ProjectionJacobians pj;
  if (!ProjectWith(*r, *jl, cam, focal_, kin_->position(point_), &u, want ? &pj : nullptr)) return false;
  residuals[0] = observed_.x - u.x;
  residuals[1] = observed_.y - u.y;
  if (!want) return true;
  const int n = kin_->num_dofs();
  if (jacobians[0]) {
    // -du/dp * dp/dtheta
    const double* jp = kin_->jacobian(point_);
    for (int row = 0; row < 2; ++row) {
      double* out = jacobians[0] + row * n;
      const double a = pj.d_point[row][0], b = pj.d_point[row][1], c = pj.d_point[row][2];
      for (int k = 0; k < n; ++k) out[k] = -(a * jp[k] + b * jp[n + k] + c * jp[2 * n + k]);
    }
  }
  if (jacobians[1]) {
    for (int row = 0; row < 2; ++row) {
      for (int k = 0; k < 3; ++k) jacobians[1][row * 3 + k] = -pj.d_rotation[row][k];
    }
  }
  if (jacobians[2]) {
    jacobians[2][0] = -pj.d_gamma[0];
    jacobians[2][1] = -pj.d_gamma[1];
  }
  if (root_unknown_ && jacobians[3]) {
    jacobians[3][0] = -1.0;
    jacobians[3][1] = 0.0;
    jacobians[3][2] = 0.0;
    jacobians[3][3] = -1.0;
  }
  return true;
}

PriorCost::PriorCost(int num_dofs, double omega) : sqrt_omega_(std::sqrt(omega)) {
  if (!(omega >= 0.0) || !std::isfinite(omega)) throw InvalidArgument("PriorCost: omega must be >= 0");
  set_num_residuals(num_dofs);
  mutable_parameter_block_sizes()->push_back(num_dofs);
}

bool PriorCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const int n = num_residuals();
  for (int k = 0; k < n; ++k) residuals[k] = sqrt_omega_ * parameters[0][k];
  if (jacobians && jacobians[0]) {
    std::fill(jacobians[0], jacobians[0] + n * n, 0.0);
    for (int k = 0; k < n; ++k) jacobians[0][k * n + k] = sqrt_omega_;
  }
  return true;
}

}  // namespace motionrecon
