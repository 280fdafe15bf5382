// The per-frame pose and camera solver of pose_solver.h: input checks, then the
// solve of a whole problem, read top to bottom:
//   1. every frame's initial camera (paper 5.3, initial_camera.h), frames without one
//      taking their neighbours';
//   2. every frame's eq. 5 solve (frame_problem.h; the dense backends in
//      packed_function.h, the robust loss in robust_residual.h), in parallel;
//   3. frames with too few features: the reference pose and an interpolated camera;
// and, when the focal length is estimated, the search that runs that solve on a few
// frames for each candidate (focal_length_search.h).
#include "motionrecon/pose_solver.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <utility>

#include "cost_functions.h"
#include "focal_length_search.h"
#include "frame_problem.h"
#include "initial_camera.h"
#include "motionrecon/rotation.h"
#include "motionrecon/status.h"
#include "parallel_for.h"

namespace motionrecon {

int SolverDofCount(const Skeleton& skeleton) {
  const DofMap& m = skeleton.dof_map();
  return m.num_dofs() - (m.root_translation() ? 3 : 0);
}

std::string SolverOptions::Validate() const {
  auto bad = [](const char* field, const std::string& what) {
    return std::string("SolverOptions.") + field + ": " + what;
  };
  if (!(prior_weight >= 0.0) || !std::isfinite(prior_weight))
    return bad("prior_weight", "must be a finite number >= 0");
  if (loss != RobustLoss::kNone && (!(loss_scale > 0.0) || !std::isfinite(loss_scale))) {
    return bad("loss_scale", "must be > 0 (normalised image units) for a robust loss");
  }
  if (!(focal_length >= 1e-3) || (std::isfinite(focal_length) && focal_length > 1e6)) {
    return bad("focal_length", "must be in [1e-3, 1e6] (normalised units) or infinity (weak perspective)");
  }
  if (max_rounds < 1) return bad("max_rounds", "must be >= 1");
  if (max_iterations < 1) return bad("max_iterations", "must be >= 1");
  if (!(round_tolerance >= 0.0)) return bad("round_tolerance", "must be >= 0");
  if (!(function_tolerance >= 0.0) || !(gradient_tolerance >= 0.0) || !(parameter_tolerance >= 0.0)) {
    return bad("function_tolerance/gradient_tolerance/parameter_tolerance", "must be >= 0");
  }
  if (num_threads < 0) return bad("num_threads", "must be >= 0 (0 = all cores)");
  if (warm_start_chunk < 1) return bad("warm_start_chunk", "must be >= 1");
  if (estimate_focal_length && (!(focal_search_min >= 1e-3) || !(focal_search_min <= 1e6))) {
    return bad("focal_search_min", "must be a number in [1e-3, 1e6] (normalised units)");
  }
  return "";
}

// A starting correction beyond this (rad per DOF) is no pose: a rotation vector repeats every 2 pi.
constexpr double kMaxThetaRadians = 100.0;

std::string PoseProblem::Validate() const {
  if (!skeleton) return "PoseProblem.skeleton: is null";
  const int nj = skeleton->num_joints();
  const size_t np = points.size();
  if (num_frames < 1) return "PoseProblem.num_frames: must be >= 1";
  if (np == 0) return "PoseProblem.points: no feature points";
  for (size_t i = 0; i < np; ++i) {
    if (points[i] < 0 || points[i] >= skeleton->num_points()) {
      return "PoseProblem.points[" + std::to_string(i) + "]: not a point of the skeleton";
    }
    for (size_t k = 0; k < i; ++k) {
      if (points[k] == points[i])
        return "PoseProblem.points: '" + skeleton->point_name(points[i]) + "' is listed twice";
    }
  }
  if (reference.size() != static_cast<size_t>(num_frames) * nj) {
    return "PoseProblem.reference: expected frames x joints = " + std::to_string(num_frames) + " x " +
           std::to_string(nj) + " rotations, got " + std::to_string(reference.size());
  }
  if (features.size() != static_cast<size_t>(num_frames) * np * 2) {
    return "PoseProblem.features: expected frames x points x 2 values";
  }
  if (weights.size() != static_cast<size_t>(num_frames) * np)
    return "PoseProblem.weights: expected frames x points values";
  if (!initial_theta.empty()) {
    const size_t n = static_cast<size_t>(SolverDofCount(*skeleton));
    if (initial_theta.size() != static_cast<size_t>(num_frames) * n) {
      return "PoseProblem.initial_theta: expected none or frames x solver DOF = " +
             std::to_string(num_frames) + " x " + std::to_string(n) + " values";
    }
    for (size_t i = 0; i < initial_theta.size(); ++i) {
      if (!std::isfinite(initial_theta[i]) || std::abs(initial_theta[i]) > kMaxThetaRadians) {
        return "PoseProblem.initial_theta[frame " + std::to_string(i / n) +
               "]: not a finite angle of at most " + std::to_string(static_cast<int>(kMaxThetaRadians)) +
               " rad";
      }
    }
  }
  if (!initial_cameras.empty()) {
    if (initial_cameras.size() != static_cast<size_t>(num_frames)) {
      return "PoseProblem.initial_cameras: expected none or one per frame (" + std::to_string(num_frames) +
             ")";
    }
    for (int f = 0; f < num_frames; ++f) {
      const Camera& c = initial_cameras[f];
      if (!std::isfinite(c.rotation.x) || !std::isfinite(c.rotation.y) || !std::isfinite(c.rotation.z) ||
          !std::isfinite(c.root_image.x) || !std::isfinite(c.root_image.y) || !(c.gamma > 0.0) ||
          !std::isfinite(c.gamma) || c.gamma < 1e-6 || c.gamma > 1e6 || std::abs(c.root_image.x) > 1e3 ||
          std::abs(c.root_image.y) > 1e3 || glm::length(c.rotation) > 1e3) {
        return "PoseProblem.initial_cameras[frame " + std::to_string(f) +
               "]: needs a rotation and a root image within 1000 and a gamma in [1e-6, 1e6]";
      }
    }
  }
  for (size_t i = 0; i < reference.size(); ++i) {
    const Quat& q = reference[i];
    const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    if (!std::isfinite(n) || std::abs(n - 1.0) > 1e-6) {
      return "PoseProblem.reference[frame " + std::to_string(i / nj) + ", joint '" +
             skeleton->joint_name(i % nj) + "']: not a unit quaternion";
    }
  }
  bool any = false;
  for (int f = 0; f < num_frames; ++f) {
    for (size_t s = 0; s < np; ++s) {
      const double w = weights[f * np + s];
      const std::string where =
          "[frame " + std::to_string(f) + ", point '" + skeleton->point_name(points[s]) + "']";
      if (!(w >= 0.0) || !(w <= 1e6)) return "PoseProblem.weights" + where + ": must be in [0, 1e6]";
      if (w > 0.0) {
        any = true;
        const double u = features[(f * np + s) * 2], v = features[(f * np + s) * 2 + 1];
        if (!std::isfinite(u) || !std::isfinite(v)) {
          return "PoseProblem.features" + where + ": not finite (give weight 0 for a missing feature)";
        }
        if (std::abs(u) > 1e3 || std::abs(v) > 1e3) {
          return "PoseProblem.features" + where +
                 ": |u| or |v| > 1000; features are normalised image "
                 "coordinates (the longer side spans [-1, 1]), not pixels";
        }
      }
    }
  }
  for (const auto* list : {&torso_points, &fallback_torso_points}) {
    const char* field = list == &torso_points ? "torso_points" : "fallback_torso_points";
    for (int point : *list) {
      if (point < 0 || point >= skeleton->num_points() ||
          std::find(points.begin(), points.end(), point) == points.end()) {
        return std::string("PoseProblem.") + field + ": point " + std::to_string(point) +
               " is not one of the feature points";
      }
    }
  }
  if (!any) return "PoseProblem.weights: every feature of every frame is missing";
  return "";
}

namespace {

using internal::Clock;
using internal::Seconds;
using internal::Shared;
using internal::Weight;

// Camera-relevant feature count: the root feature carries no information
// once it fixes the root image, and costs two unknowns when missing.
bool EnoughFeatures(const Shared& sh, int frame) {
  int present = 0;
  for (size_t s = 0; s < sh.problem.points.size(); ++s) {
    if (static_cast<int>(s) != sh.root_slot && Weight(sh.problem, frame, s) > 0.0) ++present;
  }
  const bool root_present = sh.root_slot >= 0 && Weight(sh.problem, frame, sh.root_slot) > 0.0;
  return root_present ? present >= 2 : present >= 3;
}

// Solves all frames with options.focal_length (inputs already validated).
std::vector<FrameSolution> SolveAll(const SolverOptions& options, const PoseProblem& problem,
                                    SolverSummary* summary) {
  const auto start = Clock::now();
  const Shared sh(options, problem);
  const int num_dofs = sh.num_dofs;
  const Skeleton& skel = *problem.skeleton;

  const int nf = problem.num_frames;
  const int threads = std::min(internal::ResolveThreads(options.num_threads), nf);
  // 1. Initial cameras (paper 5.3), found when a frame first needs one: with a warm start
  // only a chunk's first frame does (the others start from their predecessor's solution).
  std::vector<FrameSolution> results(nf);
  std::vector<Camera> cameras(nf), filled;
  std::vector<InitialCamera> source(nf, InitialCamera::kNone);
  std::vector<char> has_camera(nf, 0), enough(nf, 0), found(nf, 0);
  const bool given = !problem.initial_cameras.empty();
  internal::ParallelFor(nf, threads, [&](int f) { enough[f] = EnoughFeatures(sh, f); });
  const char* no_camera =
      "PoseProblem: no frame could initialise the camera: each lacks the torso features "
      "(pelvis and hips, or three torso points) or has no camera that sees every feature "
      "from the front (check focal_length)";
  if (std::none_of(enough.begin(), enough.end(), [](char c) { return c != 0; }))
    throw InvalidArgument(no_camera);
  auto find = [&](int f) {  // (each frame is one chunk's: no two threads write the same f)
    if (found[f]) return;
    found[f] = 1;
    if (!enough[f]) return;
    if (given) {
      cameras[f] = problem.initial_cameras[f];
      has_camera[f] = 1;
      source[f] = InitialCamera::kGiven;
    } else if (internal::InitialCameraOf(sh, f, &cameras[f], &source[f])) {
      has_camera[f] = 1;
    }
  };
  // A frame without a camera of its own starts from the nearest frames' (FillCameras):
  // then every frame's is found.
  auto fill = [&]() {
    internal::ParallelFor(nf, threads, [&](int f) { find(f); });
    if (std::none_of(has_camera.begin(), has_camera.end(), [](char c) { return c != 0; }))
      throw InvalidArgument(no_camera);
    filled = cameras;
    std::vector<char> has = has_camera;
    internal::FillCameras(&filled, &has);
  };

  // 2. Solve the frames: independently, or in fixed chunks when warm-starting
  // (the result never depends on the number of threads). A chunk stops (false) at a frame
  // that needs the nearest frames' cameras before they are all found.
  const int chunk = options.warm_start ? options.warm_start_chunk : 1;
  const int num_chunks = (nf + chunk - 1) / chunk;
  auto solve_chunk = [&](int c) {
    const std::vector<double>* warm = nullptr;
    Camera previous_camera;
    bool have_previous = false;
    std::vector<double> given_theta;
    for (int f = c * chunk; f < std::min(nf, (c + 1) * chunk); ++f) {
      FrameSolution& r = results[f];
      if (!enough[f]) continue;
      const bool from_previous = options.warm_start && have_previous;
      Camera init = previous_camera;
      if (from_previous) {
        r.initial_camera = InitialCamera::kPreviousFrame;
        // The flag still tells a frame whose features would not give paper 5.3's camera
        // from the pelvis and both hips (found from the features present, no fit).
        if (internal::InitialCameraSource(sh, f) != InitialCamera::kPelvisAndHips) r.flags |= kCameraFallback;
      } else {
        find(f);
        if (!has_camera[f] && filled.empty()) return false;
        init = has_camera[f] ? cameras[f] : filled[f];
        r.initial_camera = has_camera[f] ? source[f] : InitialCamera::kNeighbourFrame;
        if (r.initial_camera == InitialCamera::kNeighbourFrame ||
            r.initial_camera == InitialCamera::kTorsoPoints)
          r.flags |= kCameraFallback;
        if (!problem.initial_theta.empty()) {
          given_theta.assign(problem.initial_theta.begin() + static_cast<size_t>(f) * num_dofs,
                             problem.initial_theta.begin() + static_cast<size_t>(f + 1) * num_dofs);
          warm = &given_theta;
        }
      }
      internal::SolveFrame(sh, f, init, warm, &r);
      Camera own;
      InitialCamera own_source;
      if ((r.flags & kSolverFailure) && r.initial_camera != InitialCamera::kPelvisAndHips &&
          r.initial_camera != InitialCamera::kTorsoPoints &&
          internal::InitialCameraOf(sh, f, &own, &own_source)) {
        // A start that was not paper 5.3's (given, the previous frame's, a neighbour's) can
        // fail where that one would not, e.g. with features behind it at this focal length:
        // the frame again from its own initial camera and the reference pose.
        r = FrameSolution();
        r.initial_camera = own_source;
        if (own_source == InitialCamera::kTorsoPoints) r.flags |= kCameraFallback;
        internal::SolveFrame(sh, f, own, nullptr, &r);
      }
      if (!(r.flags & kSolverFailure)) {
        warm = &r.theta;
        previous_camera = r.camera;
        have_previous = true;
      }
    }
    return true;
  };
  std::vector<char> done(num_chunks, 0);
  internal::ParallelFor(num_chunks, threads, [&](int c) { done[c] = solve_chunk(c); });
  std::vector<int> again;
  for (int c = 0; c < num_chunks; ++c) {
    if (!done[c]) again.push_back(c);
  }
  if (!again.empty()) {
    fill();
    for (int c : again) {
      for (int f = c * chunk; f < std::min(nf, (c + 1) * chunk); ++f) results[f] = FrameSolution();
    }
    internal::ParallelFor(static_cast<int>(again.size()), threads, [&](int i) { solve_chunk(again[i]); });
  }

  // No frame solved and none with an error to show (every start failed, e.g. given cameras
  // with the body behind them and no paper 5.3 camera at this focal length): as when no frame
  // could initialise the camera, an error rather than frames of infinite error.
  bool any_solved = false;
  for (int f = 0; f < nf && !any_solved; ++f)
    any_solved = enough[f] && (!(results[f].flags & kSolverFailure) || std::isfinite(results[f].error));
  if (!any_solved) throw InvalidArgument(no_camera);

  // 3. Frames with too few features: reference pose, interpolated camera.
  std::vector<Camera> solved(nf);
  std::vector<char> has_solved(nf, 0);
  for (int f = 0; f < nf; ++f) {
    if (enough[f]) solved[f] = results[f].camera, has_solved[f] = 1;
  }
  internal::FillCameras(&solved, &has_solved);
  const int nj = skel.num_joints();
  for (int f = 0; f < nf; ++f) {
    FrameSolution& r = results[f];
    if (!enough[f]) {
      r.flags |= kTooFewFeatures;
      r.theta.assign(num_dofs, 0.0);
      r.camera = r.initial_camera_value = solved[f];
      r.error = r.initial_error = internal::FrameError(sh, f, r.theta, r.camera);
    }
    const Quat base = problem.reference[static_cast<size_t>(f) * nj];
    const DofMap& dm = sh.solver_skeleton->dof_map();
    r.root_rotation = dm.joint_dofs(0) > 0 ? base * QuatExp(dm.JointIncrement(0, r.theta.data())) : base;
  }

  if (summary) {
    *summary = SolverSummary();
    summary->num_frames = nf;
    summary->num_threads = threads;
    double sum = 0.0;
    int n = 0;
    for (const FrameSolution& r : results) {
      if (r.flags & kConverged) ++summary->num_converged;
      if (r.flags & (kTooFewFeatures | kSolverFailure)) {
        ++summary->num_flagged;
        continue;
      }
      summary->error_min = n == 0 ? r.error : std::min(summary->error_min, r.error);
      summary->error_max = n == 0 ? r.error : std::max(summary->error_max, r.error);
      sum += r.error;
      ++n;
    }
    summary->error_mean = n ? sum / n : 0.0;
    summary->total_seconds = Seconds(start, Clock::now());
    summary->focal_length = options.focal_length;
  }
  return results;
}

}  // namespace

std::vector<FrameSolution> SolveFrames(const SolverOptions& options, const PoseProblem& problem,
                                       SolverSummary* summary) {
  if (std::string e = problem.Validate(); !e.empty()) throw InvalidArgument(e);
  const int num_dofs = SolverDofCount(*problem.skeleton);
  if (num_dofs == 0) {
    throw InvalidArgument(
        "PoseProblem.skeleton: its DOF map has no rotational DOF, so there is no pose to "
        "solve for; give joints axes (DofMap)");
  }
  if (std::string e = options.Validate(); !e.empty()) throw InvalidArgument(e);
  // The cameras' rotation vectors on the short arc, |r| <= pi (the solver's parameters may
  // wind round: the same rotation, another vector).
  auto short_arc = [](std::vector<FrameSolution> results) {
    for (FrameSolution& r : results) {
      r.camera.rotation = QuatLog(QuatExp(r.camera.rotation));
      r.initial_camera_value.rotation = QuatLog(QuatExp(r.initial_camera_value.rotation));
    }
    return results;
  };
  if (!options.estimate_focal_length) return short_arc(SolveAll(options, problem, summary));
  const auto start = Clock::now();
  SolverOptions used = options;
  const auto solve_all = [](const SolverOptions& o, const PoseProblem& p) { return SolveAll(o, p, nullptr); };
  used.focal_length = internal::EstimateFocalLength(options, problem, solve_all);
  auto results = short_arc(SolveAll(used, problem, summary));
  if (summary) summary->total_seconds = Seconds(start, Clock::now());
  return results;
}

std::string SolverSummary::BriefReport() const {
  std::ostringstream s;
  s << "PoseSolver: " << num_frames << " frames, " << num_converged << " converged, " << num_flagged
    << " flagged; eq. 13 error min " << error_min << " max " << error_max << " mean " << error_mean << "; "
    << total_seconds * 1e3 << " ms on " << num_threads << " thread" << (num_threads == 1 ? "" : "s")
    << "; focal length "
    << (std::isinf(focal_length) ? std::string("inf (weak perspective)") : std::to_string(focal_length));
  return s.str();
}

}  // namespace motionrecon
