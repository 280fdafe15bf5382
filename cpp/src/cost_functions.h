// Ceres cost functions of the per-frame objective (paper eq. 5) with
// analytic Jacobians built on the forward-kinematics Jacobian.
//
//   g(theta, c) = sum_i w_i rho(|pbar_i - P_c f_i(x^r (+) theta)|^2) + omega |theta|^2
//
// Parameter blocks (all doubles):
//   theta       N   rotational DOF increments on the timewarped reference pose
//                   (the solver skeleton's DOF map has no root translation:
//                   projections are root-relative, so it would not be seen)
//   rotation    3   camera rotation vector r (camera.h)
//   gamma       1   distance / focal length
//   root_image  2   the root's image position, only when the root feature is
//                   missing in the frame (otherwise the feature is used)
// Residuals are in normalised image units (2 per feature) and sqrt(omega)
// theta for the prior; w_i and rho enter through a ceres::LossFunction
// (ceres::ScaledLoss(rho, w_i)) attached by the solver.
#pragma once

#include <ceres/cost_function.h>

#include <memory>
#include <vector>

#include "motionrecon/camera.h"
#include "motionrecon/forward_kinematics.h"

namespace motionrecon {

// The skeleton with the same DOF axes but no root translation: the DOF map
// the per-frame solver works in.
Skeleton WithoutRootTranslation(const Skeleton& skeleton);

// FK of a frame's feature points, shared by that frame's FeatureCost blocks:
// positions (root-relative, metres) and their Jacobian with respect to theta
// are computed once per distinct theta (compared by value, so it is also
// correct under Ceres' gradient checker). One instance per frame and thread.
class FrameKinematics {
 public:
  // `skeleton` must have no root translation in its DOF map. The base pose
  // is `base_rotations` (J quaternions) with the root at the origin.
  FrameKinematics(SkeletonPtr skeleton, std::vector<Quat> base_rotations, std::vector<int> points);

  // Brings the cache to theta (N = num_dofs values).
  void Update(const double* theta);
  const Vec3& position(int i) const { return positions_[i]; }
  // Row-major 3 x N block of point i.
  const double* jacobian(int i) const { return &jacobian_[static_cast<size_t>(3 * i) * num_dofs_]; }
  int num_dofs() const { return num_dofs_; }
  int num_points() const { return static_cast<int>(points_.size()); }
  const Skeleton& skeleton() const { return *skeleton_; }
  const std::vector<Quat>& base_rotations() const { return base_; }
  // The pose base (+) theta after Update (local rotations, J).
  const std::vector<Quat>& pose() const { return ws_.local_rotations; }

  // Replaces the skeleton by one that differs only in its offsets, zero ones
  // kept (the whole-clip solve's proportions: OffsetGroups), tagged with the
  // log scales it was made at; the next Update evaluates it.
  void SetSkeleton(SkeletonPtr skeleton, std::vector<double> log_scales = {});
  const std::vector<double>& log_scales() const { return log_scales_; }
  // After Update: adds d p / d log s_g of point slot i to `out` (3 x num_groups,
  // row-major), where the offsets of group g (joints and End Sites by point
  // index: groups[p], -1 for none) are the skeleton's scaled by s_g. Positions
  // are linear in the offsets, so the derivative is the sum of
  // (p_point - p_parent) over the group's offsets on the chain from the root
  // (whose own offset is not used) down to the point.
  void AddOffsetGroupJacobian(int slot, const std::vector<int>& groups, int num_groups, double* out) const;
  // After Update: the derivative in the log scales of a feature residual at point slot
  // i, observed - u with du/dp = d_point (ProjectionJacobians): 2 x num_groups, row-major,
  // written to `out`.
  void FeatureOffsetGroupJacobian(int slot, const double (&d_point)[2][3], const std::vector<int>& groups,
                                  int num_groups, double* out) const;

  // R = exp(r) and Jl(r) of the camera rotation vector r (3 values), cached
  // like the FK so that a frame's features share one evaluation.
  void CameraRotation(const double* r, const Mat3** rotation, const Mat3** left_jacobian);

 private:
  SkeletonPtr skeleton_;
  std::vector<double> log_scales_;
  std::vector<Quat> base_;
  std::vector<int> points_;
  int num_dofs_;
  FkWorkspace ws_;
  std::vector<double> theta_;
  bool valid_ = false;
  std::vector<Vec3> positions_;
  std::vector<double> jacobian_;
  std::vector<double> scratch_positions_;
  double camera_r_[3] = {0.0, 0.0, 0.0};
  bool camera_valid_ = false;
  Mat3 camera_rotation_{1.0}, camera_jl_{1.0};
};

// The actor's proportions of the whole-clip solve: the offsets of group g
// (ClipProblem.offset_groups) are the base skeleton's times exp(log s_g). It
// builds the scaled skeleton once per set of log scales and hands it to every
// frame's kinematics.
class OffsetGroups {
 public:
  // `groups`: per point of `base` (J + E) its group, -1 for none; at least one group.
  OffsetGroups(SkeletonPtr base, std::vector<int> groups);
  int num_groups() const { return num_groups_; }
  const std::vector<int>& groups() const { return groups_; }
  // Brings `kinematics` to the skeleton at `log_scales` (num_groups() values); a no-op when
  // it holds them already.
  void Apply(const double* log_scales, FrameKinematics* kinematics);

 private:
  SkeletonPtr base_;
  std::vector<int> groups_;
  int num_groups_ = 0;
  std::vector<double> last_scales_;
  SkeletonPtr last_;
};

// One feature: residual = observed - projection (2 values). Parameter
// blocks theta, rotation, gamma, and root_image if `root_is_unknown`.
class FeatureCost : public ceres::CostFunction {
 public:
  // `point` indexes the FrameKinematics' point list; `root_image` is the
  // root feature (ignored when root_is_unknown).
  FeatureCost(FrameKinematics* kinematics, int point, const Vec2& observed, double focal,
              bool root_is_unknown, const Vec2& root_image);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  FrameKinematics* kin_;
  int point_;
  Vec2 observed_;
  double focal_;
  bool root_unknown_;
  Vec2 root_image_;
};

// The reference prior sqrt(omega) theta (N residuals), one parameter block theta.
// |theta_j|^2 is exactly eq. 4's dist for joint j in full-angle units.
class PriorCost : public ceres::CostFunction {
 public:
  PriorCost(int num_dofs, double omega);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  double sqrt_omega_;
};

}  // namespace motionrecon
