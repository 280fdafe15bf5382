// The DOF map: which joint rotations (and whether the root translation) are
// free parameters of the solver, and in which basis.
//
// The DOF vector theta is laid out as
//   [ root translation (3, metres, world frame) if root_translation() ]
//   [ theta_j (k_j values, radians) for every joint j with k_j > 0, in joint order ]
// and a pose is an increment on a base pose (docs/conventions.md):
//   root = root_base + t,     q_j = q_j_base * exp(B_j theta_j),
// where B_j is the 3 x k_j matrix whose columns are the joint's unit axes,
// expressed in the joint's own (child-side) local frame. Joints with k_j = 0
// keep their base rotation.
#pragma once

#include <string>
#include <vector>

#include "motionrecon/rotation.h"

namespace motionrecon {

class DofMap {
 public:
  DofMap() = default;
  // `joint_axes[j]` holds 0..3 axes for joint j. Axes are normalised; they
  // must be finite, non-zero and linearly independent, else InvalidArgument
  // naming the joint index.
  DofMap(bool root_translation, std::vector<std::vector<Vec3>> joint_axes);

  bool root_translation() const { return root_translation_; }
  int num_joints() const { return static_cast<int>(axes_.size()); }
  // Total length of the DOF vector.
  int num_dofs() const { return num_dofs_; }
  // Number of rotational DOF of joint j (0..3).
  int joint_dofs(int j) const { return static_cast<int>(axes_[j].size()); }
  // Index of joint j's first DOF in the DOF vector (meaningful if joint_dofs(j) > 0).
  int joint_offset(int j) const { return offsets_[j]; }
  const std::vector<Vec3>& axes(int j) const { return axes_[j]; }

  // B_j theta_j: the rotation-vector increment of joint j for a DOF vector.
  Vec3 JointIncrement(int j, const double* theta) const;

  // A readable one-line description per joint with DOF, for reports.
  std::string Describe(const std::vector<std::string>& joint_names) const;

 private:
  bool root_translation_ = false;
  std::vector<std::vector<Vec3>> axes_;
  std::vector<int> offsets_;
  int num_dofs_ = 0;
};

}  // namespace motionrecon
