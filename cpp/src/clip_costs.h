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
#include <ceres/sized_cost_function.h>

#include <vector>

#include "cost_functions.h"
#include "motionrecon/clip_solver.h"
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

// The DOF vector theta of one frame split into one parameter block per joint
// that carries DOF, so that a cost depends only on the joints above its
// point: its Jacobian has those columns only, and the pose terms (prior,
// smoothness) become small per-joint blocks. `theta` is the frame's whole
// vector in the solver's memory; the blocks a cost takes are copied over it
// before the frame's FrameKinematics is brought up to date (the other joints
// do not move the cost's point, so their values there do not matter).
struct JointBlocks {
  const double* theta = nullptr;  // the frame's N values
  std::vector<int> offsets;       // first DOF of each block in theta
  std::vector<int> sizes;         // DOF of each block
  // The joints that carry DOF and move `point` of `skeleton` (nearest first).
  static JointBlocks Above(const Skeleton& skeleton, int point, const double* theta);
  // theta (N values) with the blocks replaced by parameters[0 .. sizes.size()).
  void Gather(double const* const* parameters, int num_dofs, double* full) const;
  // Brings `kinematics` to that theta (a no-op when it is already there).
  void Update(double const* const* parameters, FrameKinematics* kinematics) const;
};

// One feature of a frame with theta in joint blocks and the root image an
// unknown: residual = observed - projection (2 values). Blocks: the joint
// blocks of `blocks`, then rotation (3), gamma (1), root image (2), and with
// `free_focal` the clip's inverse focal length 1/f (1; 0: weak perspective),
// else the fixed `focal`, and with `proportions` the proportions' log scales
// (num_groups; the cost brings the kinematics to them). `point` indexes the
// FrameKinematics' point list.
class JointBlockFeatureCost : public ceres::CostFunction {
 public:
  JointBlockFeatureCost(FrameKinematics* kinematics, JointBlocks blocks, int point, const Vec2& observed,
                        double focal, bool free_focal = false, OffsetGroups* proportions = nullptr);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  FrameKinematics* kin_;
  JointBlocks blocks_;
  int point_;
  Vec2 observed_;
  double focal_;
  bool free_focal_;
  OffsetGroups* proportions_;
};

// A stance foot's contact point held at its anchor in the world:
//   residual = scale (root + f_c(theta) - a)   (3 values),
// with f_c the contact point's root-relative world position (FrameKinematics
// point `point`), root the root's world position (3) and a the contact's
// anchor (3, shared by the contact's frames). Blocks: the joint blocks of
// `blocks`, root (3), anchor (3), and with `proportions` their log scales.
class ContactCost : public ceres::CostFunction {
 public:
  ContactCost(FrameKinematics* kinematics, JointBlocks blocks, int point, double scale,
              OffsetGroups* proportions = nullptr);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  FrameKinematics* kin_;
  JointBlocks blocks_;
  int point_;
  double scale_;
  OffsetGroups* proportions_;
};

// A level camera: residual = scale (R^T e_x)_y (1 value), the sine of the
// camera's roll (its x axis in the world, tilted out of the horizontal); block:
// the camera rotation vector r (3), R = exp(r). Rolling the camera by a and the
// body by -a changes nothing in the image; real cameras (hand-held, tracking,
// broadcast) are nearly level, so this decides the body's lean, which stance
// contacts would otherwise trade for the feet.
class CameraRollCost : public ceres::SizedCostFunction<1, 3> {
 public:
  explicit CameraRollCost(double scale) : scale_(scale) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;
  // The residual without the scale and its gradient (3) for R = exp(r) with Jl(r).
  static double Roll(const Mat3& rotation, const Mat3& left_jacobian, double* gradient);

 private:
  double scale_;
};

// A camera that tilts slowly: residual = scale ((R_(k+1)^T e_z)_y - (R_k^T e_z)_y)
// (1 value), the change of the sine of the camera's pitch (its viewing axis out of
// the horizontal) from one video frame to the next; blocks: r_k (3), r_(k+1) (3).
// Tilting the camera by a and the body by -a about the camera's x axis changes
// nothing in the image; a camera operator holds the tilt far steadier than a body
// leans, so this gives the lean to the body.
class CameraTiltRateCost : public ceres::SizedCostFunction<1, 3, 3> {
 public:
  explicit CameraTiltRateCost(double scale) : scale_(scale) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;
  // (R^T e_z)_y, the sine of the pitch, and its gradient (3) for R = exp(r) with Jl(r).
  static double Tilt(const Mat3& rotation, const Mat3& left_jacobian, double* gradient);

 private:
  double scale_;
};

// A camera that does not pan: residual = scale (h_k x h_(k+1))_y (1 value), the sine of
// the change of the camera's heading from one video frame to the next, h being its viewing
// axis (R^T e_z) projected on the horizontal plane and normalised; blocks: r_k (3),
// r_(k+1) (3). Panning the camera by a about the world's vertical and turning the body by
// -a about it changes nothing in the image (the camera keeps the root in view); a camera on
// a tripod or one that follows the actor without turning does not pan, so this gives the
// turn to the body. A camera looking straight down or up has no heading: the term is 0 there.
class CameraHeadingRateCost : public ceres::SizedCostFunction<1, 3, 3> {
 public:
  explicit CameraHeadingRateCost(double scale) : scale_(scale) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;
  // The heading h (x and z of the world, unit length) of R = exp(r) with Jl(r) and its
  // Jacobian (2 x 3, row-major) in r; false (h and the Jacobian zero) for a vertical axis.
  static bool Heading(const Mat3& rotation, const Mat3& left_jacobian, double heading[2], double jacobian[6]);
  // The residual scale (h0 x h1)_y from two headings and their Jacobians (Heading), and its
  // gradients in r_k (j0) and r_(k+1) (j1).
  static double Residual(double scale, const double h0[2], const double dh0[6], const double h1[2],
                         const double dh1[6], double j0[3], double j1[3]);

 private:
  double scale_;
};

// A contact anchor's height near a given one: residual = scale (a_y - height)
// (1 value); block: the anchor (3).
class AnchorHeightCost : public ceres::SizedCostFunction<1, 3> {
 public:
  AnchorHeightCost(double height, double scale) : height_(height), scale_(scale) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  double height_;
  double scale_;
};

// eq. 5's prior on one joint's block theta (n <= 3 values) whose reference timing spreads it by
// e (ClipProblem.prior_spread): residual = sqrt(omega) (theta - a (u . theta) u), u = e / |e|,
// a = 1 - 1 / sqrt(1 + |e|^2), so |residual|^2 = omega theta^T (I + e e^T)^-1 theta.
class SpreadPriorCost : public ceres::CostFunction {
 public:
  SpreadPriorCost(int n, double omega, const double* spread);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;
  // (I + e e^T)^-1 theta into out (n values); returns theta . out, and |e|^2 in *ee.
  static double Precision(const double* e, int n, const double* theta, double* out, double* ee);

 private:
  double sqrt_omega_;
  double u_[3] = {0.0, 0.0, 0.0};
  double a_ = 0.0;
};

// Frame f's spread for the block at DOF offset o (ClipProblem.prior_spread), or nullptr for none.
inline const double* PriorSpread(const ClipProblem& problem, int f, int o) {
  if (problem.prior_spread.empty()) return nullptr;
  const size_t n = problem.prior_spread.size() / static_cast<size_t>(problem.num_frames);
  return &problem.prior_spread[static_cast<size_t>(f) * n + o];
}

// The factor on omega for joint j in frame f (ClipProblem.prior_scales; 1 when empty).
inline double PriorScale(const ClipProblem& problem, int f, int j) {
  if (problem.prior_scales.empty()) return 1.0;
  return problem.prior_scales[static_cast<size_t>(f) * problem.skeleton->num_joints() + j];
}

}  // namespace motionrecon
