// Cost functions that couple video frames in the whole-clip solve
// (clip_solver.h), with analytic Jacobians.
//
// The per-frame objective of eq. 5 decides each frame alone; these terms say
// what a clip of motion adds: a real camera is a smoothly moving body, the
// correction of the reference changes smoothly, and a stance foot stays where
// it was put down. Every residual is a physical quantity times a scale
// sigma_feature / sigma_quantity (clip_solver.h), so that a quantity one
// sigma off costs as much as a feature sigma_feature off.
#pragma once

#include <ceres/cost_function.h>

#include "motionrecon/cost_functions.h"
#include "motionrecon/rotation.h"

namespace motionrecon {

// Inverse of the right Jacobian of SO(3): log(exp(phi) exp(e)) = phi + Jr^-1(phi) e + O(e^2).
// The left one is Jl^-1(phi) = Jr^-1(-phi). Valid for |phi| < 2 pi (singular there).
Mat3 InverseRightJacobian(const Vec3& phi);

// Second difference of a vector quantity sampled at equal time steps:
// residual = scale (x[k+1] - 2 x[k] + x[k-1]) (`dim` values; parameter blocks
// x[k-1], x[k], x[k+1], `dim` each). With scale = s / dt^2 this is s times
// the acceleration.
class SecondDifferenceCost : public ceres::CostFunction {
 public:
  SecondDifferenceCost(int dim, double scale);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  int dim_;
  double scale_;
};

// Angular acceleration of a camera whose orientation is a rotation vector r
// (R = exp(r) maps world into the camera): with v(a, b) = log(R_b R_a^T), the
// rotation from one frame to the next,
//   residual = scale (v(r[k], r[k+1]) - v(r[k-1], r[k]))   (3 values),
// a second difference on the manifold (exact for any rotation vector form:
// 2 pi r / |r| + r gives the same R and the same residual). Blocks r[k-1],
// r[k], r[k+1].
class RotationSecondDifferenceCost : public ceres::CostFunction {
 public:
  explicit RotationSecondDifferenceCost(double scale);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  double scale_;
};

// A stance foot's contact point held at its anchor in the world:
//   residual = scale (root + f_c(theta) - (ax, height, az))   (3 values),
// with f_c the contact point's root-relative world position (FrameKinematics
// point `point`), root the root's world position (3) and (ax, az) the
// contact's horizontal anchor (2, shared by the contact's frames); the height
// is fixed. Blocks theta (N), root (3), anchor (2).
class ContactCost : public ceres::CostFunction {
 public:
  ContactCost(FrameKinematics* kinematics, int point, double height, double scale);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  FrameKinematics* kin_;
  int point_;
  double height_;
  double scale_;
};

}  // namespace motionrecon
