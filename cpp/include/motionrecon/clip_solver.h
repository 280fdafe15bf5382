// The whole-clip solve: every video frame's pose, camera and root position
// at once, so that the frames make one coherent motion.
//
// The per-frame solve (pose_solver.h) decides each frame alone from eq. 5.
// A frame's depth, its mirrored camera branch and the world path of the root
// are not decided by one image, but by the frames around it. Starting from
// the per-frame solution, this solve minimises over all frames k together
//
//   sum_k [ sum_i w_ki rho(|pbar_ki - P_c_k f_i(x^r_k (+) theta_k)|^2)      eq. 5's features
//           + omega |theta_k|^2 ]                                          eq. 5's prior (eq. 4)
//   + sum_k s_pose^2     |theta_{k+1} - 2 theta_k + theta_{k-1}|^2          the correction changes smoothly
//   + sum_k s_cam^2      |log(R_{k+1} R_k^T) - log(R_k R_{k-1}^T)|^2        a camera is a smoothly moving
//   body
//   + sum_k s_dist^2     (gamma_{k+1} - 2 gamma_k + gamma_{k-1})^2 / gbar^2
//   + sum_k s_image^2    |u0_{k+1} - 2 u0_k + u0_{k-1}|^2                    the root's image
//   + sum_k s_roll^2     ((R_k^T e_x)_y)^2                                    a level camera
//   + sum_k s_tilt^2     ((R_{k+1}^T e_z)_y - (R_k^T e_z)_y)^2                a steadily tilted camera
//   + sum_k s_root^2     |p_{k+1} - 2 p_k + p_{k-1}|^2                       the root's world path
//   + sum_contacts sum_{k in contact} s_contact^2 |p_k + f_c(theta_k) - a|^2 stance foot planted
//   + sum_contacts s_height^2 (a_y - h)^2                                     near the reference's height
//   + sum_g s_prop^2 (log s_g)^2                                              the reference's proportions
//
// with u0_k the root's image position (an unknown in every frame: an observed
// root feature is one more feature term, so a detector's noisy pelvis does
// not pin the camera), p_k the root's world position and a = (a_x, h, a_z)
// a contact's anchor (unknown; its height near the reference's h). P_c_k
// projects with the clip's focal length f: given, or (estimate_focal_length)
// one more unknown 1/f shared by every frame. With ClipProblem.offset_groups
// the actor's proportions are unknowns too: the offsets
// of group g are the skeleton's times s_g, shared by every frame, and the
// prior holds log s_g near 0 (the reference's proportions; the overall size,
// which a camera's distance trades for, stays near the reference's). Each
// scale is s = sigma_feature / (sigma_quantity dt^2) for the accelerations,
// sigma_feature / (sigma_tilt_rate dt) for the tilt rate and
// sigma_feature / sigma_contact for contacts: a quantity one sigma off
// costs as much as one feature coordinate sigma_feature off, so the weights
// are stated in physical units (ClipSolverOptions). docs/reconstruct.md
// explains each term and the scan behind the defaults.
//
// Ceres (sparse normal Cholesky): the problem is block-banded in time, plus
// one small block per contact. theta is split into one parameter block per
// joint that carries DOF, so that a feature's Jacobian has only the joints
// above it and the pose terms are small blocks; forward kinematics runs once
// per frame and evaluation point (a ceres::EvaluationCallback).
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "motionrecon/camera.h"
#include "motionrecon/pose_solver.h"
#include "motionrecon/skeleton.h"

namespace motionrecon {

// How the whole-clip objective is minimised: our structured Levenberg-Marquardt
// (theta eliminated frame by frame, time linear in the frames; the default),
// or ceres::Solve with sparse normal Cholesky (the reference it is tested
// against; 10-100x slower).
enum class ClipBackend { kStructured, kCeres };

// The most offset groups (ClipProblem.offset_groups) a whole-clip solve takes.
constexpr int kMaxOffsetGroups = 64;
// The loosest prior on the proportions (ClipSolverOptions.proportion_sigma): a camera's distance
// trades for the overall size, which only the prior holds.
constexpr double kMaxProportionSigma = 0.2;

struct ClipSolverOptions {
  ClipBackend backend = ClipBackend::kStructured;
  double prior_weight = 1e-3;  // omega of eq. 5
  // A joint whose correction exceeds this angle (radians) meets a prior that grows only
  // linearly beyond it (a Huber loss on the joint's |theta_j|): the reference pulls hard on
  // small corrections, and the features win where the actor clearly does something else
  // (arms holding a sign in a walk). 0: eq. 5's quadratic prior.
  double prior_robust_angle = 0.0;
  RobustLoss loss = RobustLoss::kHuber;  // on each feature term: a detector's faults are the rule
  double loss_scale = 0.01;              // normalised image units (2 feature_sigma)
  double feature_sigma = 0.005;          // normalised image units: the yardstick of the weights below
  double pose_accel_sigma = 40.0;   // rad/s^2, second derivative of theta (the correction, not the motion)
  double camera_accel_sigma = 3.0;  // rad/s^2, the camera's angular acceleration
  double camera_roll_sigma = 0.05;  // rad (sine of): how far from level the camera may roll
  // rad/s (of the pitch's sine): how fast the camera tilts; infinity (the default): no term.
  // For a camera on a tripod or held steady: on the accuracy suites 0.3 gains 0.7-0.8 mm at
  // 2.5-5 px, but costs up to 6 mm on a short walk under a detector's errors
  // (docs/reconstruct.md).
  double camera_tilt_rate_sigma = std::numeric_limits<double>::infinity();
  // rad/s (of the heading change's sine): how fast the camera pans about the world's vertical;
  // infinity (the default): no term. For a camera that does not pan (a tripod, a camera that
  // follows the actor without turning): panning the camera and turning the body the other way
  // about the vertical change nothing in the image, so this gives the turn to the body.
  double camera_heading_rate_sigma = std::numeric_limits<double>::infinity();
  double distance_accel_sigma = 3.0;     // 1/s^2, of gamma relative to its clip mean
  double root_image_accel_sigma = 20.0;  // normalised image units / s^2
  double root_accel_sigma = 10.0;        // m/s^2, the root's world acceleration
  // m: how far a contact's anchor may sit from the reference's height for its point (the
  // reference's foot heights are another person's; held hard, they tilt the whole body).
  double contact_height_sigma = 0.03;
  double contact_sigma = 0.003;  // m, how far a stance foot's contact point may leave its anchor
  // From the branch choice's start the solve settles in a few iterations: on the harder
  // accuracy pairings 3, 6, 10 and 50 iterations give the same MPJPE to 1 mm.
  int max_iterations = 6;
  // Structured backend: conjugate-gradient iterations per step on the exact step equations
  // (theta's smoothness couples frames; the per-frame elimination is their preconditioner).
  // On the harder and the classic accuracy pairings (25 and 30 Hz) 5 and 10 give the same
  // MPJPE to 0.1 mm; faster video needs more (the coupling grows as 1/dt^4), and the Python
  // pipeline scales this budget with the square of the rate above 25 Hz (reconstruct.CG_RATE).
  int linear_iterations = 5;
  double linear_tolerance = 0.03;    // stop the conjugate gradients at this residual relative to the gradient
  double function_tolerance = 1e-6;  // relative change of the cost (ceres::Solve's rule)
  // The clip's focal length: held at ClipProblem.focal_length (false), or one more
  // unknown, started there: 1/f in [0, 1 / min_focal_length] (0: weak perspective; an
  // estimate below 1e-6 is reported as weak perspective). min_focal_length: 1e-3 to 1e6.
  bool estimate_focal_length = false;
  double min_focal_length = 0.5;  // normalised units (a ~127-degree field of view across the long side)
  // Structured backend: threads for the per-frame work (0: all cores; the process's pool,
  // at most one thread per 16 frames). The result does not depend on it.
  int num_threads = 0;
  // With ClipProblem.offset_groups: how far (log scale, about a fraction of the length) a
  // group of offsets may be from the skeleton's. People of one height differ by a few per
  // cent in their segments' lengths.
  double proportion_sigma = 0.08;
  // "" if valid, else a message naming the field.
  std::string Validate() const;
};

// A stance foot's contact: skeleton point `point` stays at one world position
// (unknown, its height near `height`) from video frame first_frame to
// last_frame (inclusive).
struct ClipContact {
  int point = 0;
  int first_frame = 0;
  int last_frame = 0;
  double height = 0.0;  // m, the reference's height for the point
};

struct ClipProblem {
  SkeletonPtr skeleton;     // its DOF map gives the unknowns (root translation ignored)
  std::vector<int> points;  // P feature points (skeleton point indices, distinct)
  int num_frames = 0;
  double frame_time = 0.0;                 // s between video frames
  double focal_length = kWeakPerspective;  // (the start, with estimate_focal_length)
  std::vector<Quat> reference;             // F x J (timewarped reference)
  std::vector<double> features;            // F x P x 2 normalised image coordinates
  std::vector<double> weights;             // F x P confidences, 0 = missing
  // Where the solve starts (e.g. the per-frame solution):
  std::vector<double> theta;           // F x SolverDofCount
  std::vector<Camera> cameras;         // F
  std::vector<double> root_positions;  // F x 3, world, metres
  std::vector<ClipContact> contacts;
  // The actor's proportions as unknowns: per skeleton point (joints,
  // then End Sites: J + E values) the group its offset belongs to, -1 for none; empty: the
  // skeleton's proportions are held. G = the largest group + 1 (at most 64 groups).
  std::vector<int> offset_groups;
  std::vector<double> log_scales;  // G, where they start (empty: 0, the skeleton as given)
  // F x J factors on omega, per frame and joint (a joint without DOF has none to scale); empty:
  // 1 everywhere. E.g. a prior looser where the reference moves fast (its timing is least sure).
  std::vector<double> prior_scales;
  // F x SolverDofCount: per frame, how far the reference's timing spreads each joint's pose, in
  // units of the joint's prior sigma (sigma / sqrt(its prior_scales factor); e: the reference's
  // DOF velocity times a time): the prior's covariance for a joint's block is that sigma^2
  // (I + e e^T), so the actor may differ from the reference along its motion more than across
  // it. Empty: none (I).
  std::vector<double> prior_spread;
  std::string Validate() const;
};

struct ClipResult {
  std::vector<double> theta;                    // F x N
  std::vector<Camera> cameras;                  // F (rotation vectors on the short arc, |r| <= pi)
  std::vector<double> root_positions;           // F x 3
  std::vector<double> anchors;                  // contacts x 3 (x, y, z)
  std::vector<double> errors;                   // eq. 13 per frame (0 where no feature)
  double focal_length = kWeakPerspective;       // the problem's, or the estimate
  std::vector<double> log_scales;               // G: the proportions' estimate (offset_groups)
  double initial_cost = 0.0, final_cost = 0.0;  // 1/2 the objective above
  int iterations = 0;
  bool converged = false;
  double seconds = 0.0;
  std::string report;  // Ceres' brief report
};

// Solves the clip. Throws InvalidArgument naming the field for invalid
// options or data, before Ceres sees them.
ClipResult SolveClip(const ClipSolverOptions& options, const ClipProblem& problem);

}  // namespace motionrecon
