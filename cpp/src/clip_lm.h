// The structured Levenberg-Marquardt of the whole-clip solve (clip_solver.h),
// the default backend: the same objective as the Ceres backend, solved in
// time linear in the number of frames.
//
// Per frame k the unknowns are theta_k (N) and y_k = (r, gamma, root image,
// root position) (9); contacts add an anchor (3) each, the proportions (with
// offset groups) a log scale per group and an unknown focal length 1/f, the
// last two shared by every frame (anchors, log scales and 1/f: the shared
// unknowns). Every term but one couples the frames only through the y's and
// the shared unknowns: the features, the prior and the contacts are per frame,
// and the camera's acceleration and tilt rate, the distance, root-image and
// root-path accelerations involve y's alone. So each step eliminates theta_k
// frame by frame (an N x N Cholesky inside the envelope of the limbs, children
// before parents: envelope_cholesky.h) and solves the reduced system in the
// y's and the shared unknowns (9 per frame, banded, with a border of shared
// ones: a sparse Cholesky), then substitutes back.
//
// The one exception is the smoothness of theta (second differences across
// frames). Its gradient is exact, but its Hessian enters only through a
// diagonal that majorises it (Gershgorin: 16 s^2 per DOF in the interior; the
// cross-frame blocks are left out of the step's matrix), so that the
// elimination stays per frame and a step never overshoots because of it. The step is then an
// inexact Newton step; every step is accepted only if it lowers the true
// objective, so the solve still descends to the objective's minimum, in a few
// more iterations where the smoothness is stiff (high frame rates).
//
// Robust losses (Huber / Cauchy on the features, Huber on the joint priors)
// enter by iteratively reweighted least squares: weights rho'(s) on the
// gradient and the Hessian.
#pragma once

#include "motionrecon/clip_solver.h"

namespace motionrecon::internal {

ClipResult SolveClipStructured(const ClipSolverOptions& options, const ClipProblem& problem);

// The focal length of an estimated 1/f: weak perspective below 1e-6 (f above 1e6, beyond
// what a ClipProblem takes), so that the estimate can start another solve.
inline double EstimatedFocal(double inverse) { return inverse < 1e-6 ? kWeakPerspective : 1.0 / inverse; }

}  // namespace motionrecon::internal
