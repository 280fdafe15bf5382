// Motion displacement maps (paper section 5.4, eqs. 6-8).
//
// Between a motion x and a reference x^r of the same skeleton topology and
// frame count, frame by frame:
//   x (-) x^r:  v_j = log(q_j^r^-1 q_j)   (full-angle rotation vectors, short arc)
//               root: p - p^r             (metres, world frame)
//   x^r (+) d:  q_j = q_j^r exp(v_j),  p = p^r + d_root
// so x^r (+) (x (-) x^r) = x. In DOF coordinates (the skeleton's DOF map,
// dof_map.h) a joint's displacement is the least-squares projection of v_j on
// its axes, theta_j = (B^T B)^-1 B^T v_j (exact when v_j lies in their span),
// and (+) is q_j^r exp(B_j theta_j): the parameterisation of the solver.
//
// SmoothDofDisplacement fits the samples of a DOF displacement map with
// multilevel B-splines (multilevel_bspline.h) and applies the smooth map
// d(t) to a reference sampled at other times (eq. 8: x^c(t) = x^r(t) (+) d(t)).
#pragma once

#include <vector>

#include "motionrecon/motion.h"
#include "motionrecon/multilevel_bspline.h"

namespace motionrecon {

struct Displacement {
  int num_frames = 0;
  int num_joints = 0;
  std::vector<Vec3> root;       // F: p - p^r
  std::vector<Vec3> rotations;  // F x J: log(q^r^-1 q)
};

// x (-) reference. Throws InvalidArgument unless both motions have the same
// topology and frame count.
Displacement DisplacementOf(const Motion& x, const Motion& reference);

// reference (+) d (the reference's skeleton and frame time).
Motion AddDisplacement(const Motion& reference, const Displacement& d);

// x (-) reference in DOF coordinates: F x N row-major (N = the reference
// skeleton's DOF count; the root translation first when the map has it).
std::vector<double> DofDisplacementOf(const Motion& x, const Motion& reference);

// reference (+) theta for F x N DOF values.
Motion AddDofDisplacement(const Motion& reference, const std::vector<double>& theta);

// Fits the K x N DOF displacement samples `theta` at `sample_times`
// (seconds on the reference's clock, inside [0, duration]) with `options`
// (its knot spacing in seconds; the domain defaults to the reference's
// whole clip) and returns reference (+) d(t) at every reference frame.
// `weights` (K, or empty) weight the samples; NaN entries of theta are
// missing values.
Motion SmoothDofDisplacement(const Motion& reference, const std::vector<double>& sample_times,
                             const std::vector<double>& theta, const std::vector<double>& weights,
                             MultilevelBSpline::Options options);

}  // namespace motionrecon
