// The per-frame pose + camera solver (paper section 5, eqs. 2-5, Fig. 4).
//
// For every video frame t, find the rotation increments theta on the
// timewarped reference pose x^r(t) and the reduced camera c = (r, gamma)
// (camera.h) minimising eq. 5:
//   sum_i w_i rho(|pbar_i - P_c f_i(x^r (+) theta)|^2) + omega |theta|^2,
// where |theta_j|^2 = |log(q_r^-1 q)|^2 is eq. 4's dist in full-angle units.
// Frames are independent and solved in parallel; the result does not depend
// on the number of threads.
//
// Gauge: rotating the root by Q and the camera by Q^-1 gives the same image.
// The prior keeps the root's increment small, so the camera takes up the
// global orientation; compare cameras through exp(r) * R_root, which is
// gauge-free.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "motionrecon/camera.h"
#include "motionrecon/skeleton.h"

namespace motionrecon {

enum class RobustLoss { kNone, kHuber, kCauchy };
enum class SolveStrategy {
  kAlternating,  // camera with the body fixed, then the body with the camera fixed, repeated (Fig. 4)
  kJoint,        // camera and body together
  kCameraOnly,   // the camera alone, the body kept at the given pose (how well a motion fits: Table 2's rows)
};
enum class SolverBackend {
  kDenseLm,       // our Levenberg-Marquardt on the structured normal equations (prior as a diagonal)
  kCeresProblem,  // ceres::Problem + ceres::Solve (dense normal Cholesky) on the same objective
};

struct SolverOptions {
  double prior_weight = 1e-3;  // omega (normalised units^2 per rad^2)
  RobustLoss loss = RobustLoss::kNone;
  double loss_scale = 0.02;                // normalised image units (Huber / Cauchy)
  double focal_length = kWeakPerspective;  // f, normalised units, or kWeakPerspective
  // Estimate f for the whole clip instead (focal_length is then ignored):
  // the f in [focal_search_min, infinity] that minimises the summed eq. 5
  // over up to 8 evenly spaced frames (a golden-section search over 1/f to
  // 1% of its range).
  bool estimate_focal_length = false;
  double focal_search_min = 0.5;  // normalised units (0.5: a ~127 deg field of view across the long side)
  // The joint solve is the default: on the shipped clips it reaches a lower
  // objective in ~20x fewer iterations than the paper's alternation
  // (docs/solver.md has the measurements).
  SolveStrategy strategy = SolveStrategy::kJoint;
  SolverBackend backend = SolverBackend::kDenseLm;
  int max_rounds = 30;             // alternation rounds
  double round_tolerance = 1e-10;  // stop alternating when the objective falls by less (relative)
  int max_iterations = 100;        // Levenberg-Marquardt iterations per (sub)solve
  // Stop when a step changes the objective by less than this fraction of its
  // current value (ceres::Solve's rule), the step is this small relative to
  // the parameters, or the gradient's max norm falls below gradient_tolerance. Ceres' default values
  // (docs/solver.md measures what tighter ones buy).
  double function_tolerance = 1e-6;
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;
  int num_threads = 0;       // 0: all cores (at most 256 and the frame count are used)
  bool warm_start = false;   // start frame t from frame t-1's solution (within chunks)
  int warm_start_chunk = 8;  // frames per sequential chunk when warm-starting

  // "" if valid, else a message naming the field and the allowed values.
  std::string Validate() const;
};

// The data of a clip: per frame the base pose and the 2D features.
struct PoseProblem {
  SkeletonPtr skeleton;     // its DOF map gives the unknowns (root translation is ignored)
  std::vector<int> points;  // P feature points (skeleton point indices, distinct)
  int num_frames = 0;
  std::vector<Quat> reference;   // F x J local rotations of the (timewarped) reference
  std::vector<double> features;  // F x P x 2 normalised image coordinates
  std::vector<double> weights;   // F x P confidences w >= 0; 0 marks a missing feature
  // Optional: where each frame's solve starts (empty, or one camera per
  // frame), instead of the initial camera of paper 5.3. The root image of a
  // frame whose root feature is present is that feature regardless.
  std::vector<Camera> initial_cameras;
  // Optional: where each frame's theta starts (empty, or F x SolverDofCount values), instead
  // of the reference pose (theta = 0); e.g. another solve's result for a nearby problem.
  std::vector<double> initial_theta;
  // Optional: the skeleton points paper 5.3 fits each frame's initial camera to, each
  // among `points`: the pelvis and both hips (torso_points), and the torso points that
  // stand in when one of those is missing (fallback_torso_points). Both empty: the
  // CMU skeleton's by name, else the feature points nearest the root in the rest pose.
  std::vector<int> torso_points, fallback_torso_points;

  // "" if valid, else a message naming the field, frame and point.
  std::string Validate() const;
};

// Flags of a frame's result (bit mask).
enum FrameFlag : uint32_t {
  kConverged = 1u << 0,           // the last solve reported convergence
  kTooFewFeatures = 1u << 1,      // kept the reference pose and an interpolated camera
  kCameraFallback = 1u << 2,      // initial camera not from pelvis + both hips (warm start: the
                                  // features lack them, the start being the previous frame's)
  kRootImageEstimated = 1u << 3,  // the root feature was missing: its image was solved for
  kIterationLimit = 1u << 4,      // stopped by max_iterations or max_rounds
  kSolverFailure = 1u << 5,       // the solve could not start or failed (kept the initial values)
};

// How the initial camera was found (paper 5.3).
// kPreviousFrame: a warm start's frame, from its predecessor's solved camera.
enum class InitialCamera { kPelvisAndHips, kTorsoPoints, kNeighbourFrame, kGiven, kPreviousFrame, kNone };

struct FrameSolution {
  std::vector<double> theta;  // the displacement d(i) of eq. 6 in the solver DOF vector (no root translation)
  Quat root_rotation;         // the solved root rotation (world)
  Camera camera;              // rotation vector on the short arc, |r| <= pi
  Camera initial_camera_value;  // where the solve started (paper 5.3, or the fallback)
  double error = 0.0;           // eq. 13: sum over present features of |pbar - P_c f(x)|^2
  double objective = 0.0;       // eq. 5 at the solution (weights, robust loss and prior included)
  double initial_error = 0.0;   // eq. 13 at the reference pose and the initial camera
  int iterations = 0;           // Levenberg-Marquardt iterations over all sub-solves
  int rounds = 0;               // alternation rounds (1 for the joint solve)
  double time_seconds = 0.0;
  uint32_t flags = 0;
  InitialCamera initial_camera = InitialCamera::kNone;
};

struct SolverSummary {
  int num_frames = 0;
  int num_converged = 0;
  int num_flagged = 0;                                        // too few features or solver failure
  double error_min = 0.0, error_max = 0.0, error_mean = 0.0;  // eq. 13 over solved frames
  double total_seconds = 0.0;                                 // wall clock
  int num_threads = 1;
  double focal_length = kWeakPerspective;  // the one used (given or estimated)
  std::string BriefReport() const;         // one line
};

// The solver DOF vector layout: `skeleton`'s DOF map without root
// translation. Its size is the length of FrameSolution::theta.
int SolverDofCount(const Skeleton& skeleton);

// Solves every frame. Throws InvalidArgument (naming the field) for invalid
// options or problem data before any solve starts.
std::vector<FrameSolution> SolveFrames(const SolverOptions& options, const PoseProblem& problem,
                                       SolverSummary* summary);

}  // namespace motionrecon
