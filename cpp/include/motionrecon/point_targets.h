// Damped least-squares IK for point targets, frame by frame (paper section
// 6.1: holding a stance foot in place, in the spirit of Lee & Shin 1999).
//
// For each target (frame f, point i, world position x), find the change
// delta of chosen DOF of the skeleton's DOF map that minimises
//   |p_i(m_f (+) delta) - x|^2 + damping |delta|^2
// by Gauss-Newton steps on the analytic point Jacobian (forward_kinematics.h),
// starting from delta = 0 (the motion's pose). Frames are independent; the
// targets of one frame are solved together (the sum of their squared misses).
#pragma once

#include <vector>

#include "motionrecon/motion.h"

namespace motionrecon {

struct PointTarget {
  int frame = 0;     // motion frame
  int point = 0;     // skeleton point (joint or End Site)
  Vec3 target{0.0};  // world position, metres
};

// Returns targets.size() x dofs.size() DOF changes (row-major; the targets of
// one frame share their frame's change), in the order of `dofs` (indices into the DOF vector; the root
// translation may be among them). Throws InvalidArgument for an out-of-range frame, point or DOF, a negative
// damping or fewer than 1 iteration.
std::vector<double> SolvePointTargets(const Motion& motion, const std::vector<PointTarget>& targets,
                                      const std::vector<int>& dofs, int iterations, double damping);

}  // namespace motionrecon
