// Private: the clip-wide focal length, when it is estimated (SolverOptions::
// estimate_focal_length).
//
// A golden-section search over u = 1/f in [0, 1 / focal_search_min] (u = 0 is weak
// perspective) for the f that minimises the summed eq. 5 objective of up to 8 frames
// spread over the clip, each solve done by the caller's whole-problem solver.
#pragma once

#include <functional>
#include <vector>

#include "motionrecon/pose_solver.h"

namespace motionrecon::internal {

// Solves every frame of a problem with the options' focal length (inputs already
// valid); throws InvalidArgument when no frame can start a camera.
using FrameSolve = std::function<std::vector<FrameSolution>(const SolverOptions&, const PoseProblem&)>;

// The frames `frames` of a problem as a problem of their own.
PoseProblem SubProblem(const PoseProblem& p, const std::vector<int>& frames);

// The focal length (or kWeakPerspective) that `solve` finds best for `problem`.
double EstimateFocalLength(const SolverOptions& options, const PoseProblem& problem, const FrameSolve& solve);

}  // namespace motionrecon::internal
