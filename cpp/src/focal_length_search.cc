#include "focal_length_search.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "motionrecon/status.h"

namespace motionrecon::internal {
namespace {

// The focal-length search: frames it solves, and its tolerance on 1/f
// relative to the searched range.
constexpr int kFocalFrames = 8;
constexpr double kFocalTolerance = 1e-2;

}  // namespace

PoseProblem SubProblem(const PoseProblem& p, const std::vector<int>& frames) {
  PoseProblem q;
  q.skeleton = p.skeleton;
  q.points = p.points;
  q.torso_points = p.torso_points;
  q.fallback_torso_points = p.fallback_torso_points;
  q.num_frames = static_cast<int>(frames.size());
  const size_t nj = p.skeleton->num_joints(), np = p.points.size();
  for (int f : frames) {
    q.reference.insert(q.reference.end(), p.reference.begin() + f * nj, p.reference.begin() + (f + 1) * nj);
    q.features.insert(q.features.end(), p.features.begin() + f * np * 2,
                      p.features.begin() + (f + 1) * np * 2);
    q.weights.insert(q.weights.end(), p.weights.begin() + f * np, p.weights.begin() + (f + 1) * np);
  }
  return q;
}

// Clip-wide focal length minimising the summed objective of (up to 8
// evenly spaced) frames: golden-section search over u = 1/f in
// [0, 1 / focal_search_min]; u = 0 is weak perspective.
double EstimateFocalLength(const SolverOptions& options, const PoseProblem& problem,
                           const FrameSolve& solve) {
  // Up to kFocalFrames frames spread over the clip, each the best-observed of its stretch.
  std::vector<int> frames;
  const int count = std::min(problem.num_frames, kFocalFrames);
  const size_t np = problem.points.size();
  for (int i = 0; i < count; ++i) {
    const int a = i * problem.num_frames / count, b = (i + 1) * problem.num_frames / count;
    int best = a, best_present = -1;
    for (int f = a; f < b; ++f) {
      int present = 0;
      for (size_t k = 0; k < np; ++k) present += problem.weights[f * np + k] > 0.0;
      if (present > best_present) best = f, best_present = present;
    }
    frames.push_back(best);
  }
  PoseProblem sub = SubProblem(problem, frames);
  bool whole_clip = false;
  // Each evaluation starts from the poses and cameras the previous one solved (a nearby
  // focal length): no initial-camera fits and a few iterations. If that start fails for a
  // frame (a feature behind the camera), the evaluation is redone from paper 5.3's start.
  std::vector<Camera> warm_cameras;
  std::vector<double> warm_theta;
  auto cost = [&](double u) {
    SolverOptions o = options;
    o.focal_length = u > 0.0 ? 1.0 / u : kWeakPerspective;
    for (;;) {
      try {
        const bool warm = warm_cameras.size() == static_cast<size_t>(sub.num_frames);
        sub.initial_cameras = warm ? warm_cameras : std::vector<Camera>();
        sub.initial_theta = warm ? warm_theta : std::vector<double>();
        std::vector<FrameSolution> results = solve(o, sub);
        const auto failed = [](const FrameSolution& r) { return (r.flags & kSolverFailure) != 0; };
        if (warm && std::any_of(results.begin(), results.end(), failed)) {
          sub.initial_cameras.clear(), sub.initial_theta.clear();
          results = solve(o, sub);
        }
        sub.initial_cameras.clear(), sub.initial_theta.clear();
        double total = 0.0;
        warm_cameras.clear(), warm_theta.clear();
        for (const FrameSolution& r : results) {
          total += r.objective;
          warm_cameras.push_back(r.camera);
          warm_theta.insert(warm_theta.end(), r.theta.begin(), r.theta.end());
        }
        if (warm_theta.size() != warm_cameras.size() * static_cast<size_t>(SolverDofCount(*sub.skeleton))) {
          warm_cameras.clear(), warm_theta.clear();
        }
        return total;
      } catch (const InvalidArgument&) {
        // No camera could start on the chosen frames: use the whole clip;
        // if even that fails, this focal length cannot explain the features.
        if (whole_clip) return std::numeric_limits<double>::infinity();
        sub = problem;
        sub.initial_cameras.clear(), sub.initial_theta.clear();
        warm_cameras.clear(), warm_theta.clear();
        whole_clip = true;
      }
    }
  };
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  double a = 0.0, b = 1.0 / options.focal_search_min;
  double c = b - phi * (b - a), d = a + phi * (b - a);
  double fc = cost(c), fd = cost(d);
  // To 1% of the searched range of 1/f: finer than the estimate's own spread
  // (docs/solver.md), at 10 golden steps.
  for (int it = 0; it < 20 && b - a > kFocalTolerance * (1.0 / options.focal_search_min); ++it) {
    if (fc < fd) {
      b = d, d = c, fd = fc;
      c = b - phi * (b - a), fc = cost(c);
    } else {
      a = c, c = d, fc = fd;
      d = a + phi * (b - a), fd = cost(d);
    }
  }
  const double u = fc < fd ? c : d;
  // Weak perspective wins when the end of the interval does at least as well.
  return cost(0.0) <= std::min(fc, fd) ? kWeakPerspective : 1.0 / u;
}

}  // namespace motionrecon::internal
