// The per-frame pose + camera solver on real CMU frames (paper section 5).
//
// The "video" is CMU 10_01 (a kick) seen by a side camera at 24 Hz around the
// ball impact, 17 joint features with 0.002 (normalised units, ~1 px) noise;
// the reference is another kick of the same subject, CMU 10_02, aligned on its
// own impact (a stand-in for the timewarp). 51 frames, 40-DOF map.
// Run through benchmarks/run_solver_benchmarks.py, which writes the results
// and puts them next to scipy.optimize.least_squares.
#include <benchmark/benchmark.h>

#include <random>

#include "cost_functions.h"
#include "motionrecon/bvh.h"
#include "motionrecon/forward_kinematics.h"
#include "motionrecon/pose_solver.h"

namespace {

using namespace motionrecon;

const char* const kFeatures[] = {"Hips",         "LeftUpLeg", "LeftLeg",     "LeftFoot",     "LeftToeBase",
                                 "RightUpLeg",   "RightLeg",  "RightFoot",   "RightToeBase", "Neck",
                                 "Head",         "LeftArm",   "LeftForeArm", "LeftHand",     "RightArm",
                                 "RightForeArm", "RightHand"};

const PoseProblem& Clip() {
  static const PoseProblem problem = [] {
    const std::string dir = std::string(MOTIONRECON_DATA_DIR) + "/mocap/";
    const Motion truth = ReadBvh(dir + "cmu_10_01_soccer_kick.bvh");
    const Motion reference = ReadBvh(dir + "cmu_10_02_soccer_kick.bvh");
    const Skeleton& s = truth.skeleton();
    PoseProblem p;
    p.skeleton = truth.skeleton_ptr();
    for (const char* n : kFeatures) p.points.push_back(s.PointIndex(n));
    p.num_frames = 51;
    std::mt19937 rng(42);
    std::normal_distribution<double> noise(0.0, 0.002);
    FkWorkspace ws(s);
    Camera cam;
    cam.rotation = Vec3(0.05, 1.45, 0.0);
    cam.gamma = 2.4;
    for (int i = 0; i < p.num_frames; ++i) {
      const int f = 597 + 5 * (i - 25);  // 24 Hz around the impact (frame 597)
      const int r = 350 + 5 * (i - 25);  // the reference's impact is frame 350
      ForwardKinematics(s, Vec3(0.0), truth.frame_rotations(f), &ws);
      for (int point : p.points) {
        Vec2 u;
        Project(cam, kWeakPerspective, ws.positions[point] - ws.positions[0], &u);
        p.features.push_back(u.x + noise(rng));
        p.features.push_back(u.y + noise(rng));
        p.weights.push_back(1.0);
      }
      p.reference.insert(p.reference.end(), reference.frame_rotations(r),
                         reference.frame_rotations(r) + s.num_joints());
    }
    return p;
  }();
  return problem;
}

PoseProblem OneFrame(int i) {
  const PoseProblem& c = Clip();
  PoseProblem p;
  p.skeleton = c.skeleton;
  p.points = c.points;
  p.num_frames = 1;
  const size_t nj = c.skeleton->num_joints(), np = c.points.size();
  p.reference.assign(c.reference.begin() + i * nj, c.reference.begin() + (i + 1) * nj);
  p.features.assign(c.features.begin() + i * np * 2, c.features.begin() + (i + 1) * np * 2);
  p.weights.assign(c.weights.begin() + i * np, c.weights.begin() + (i + 1) * np);
  return p;
}

SolverOptions Options(int strategy, int backend) {
  SolverOptions o;
  o.strategy = strategy == 0 ? SolveStrategy::kJoint : SolveStrategy::kAlternating;
  o.backend = backend == 0 ? SolverBackend::kDenseLm : SolverBackend::kCeresProblem;
  o.num_threads = 1;
  return o;
}

// One frame at a time (initial camera + solve), cycling through the clip.
// Args: strategy (0 joint, 1 alternating), backend (0 our structured LM, the
// default; 1 ceres::Problem + ceres::Solve on the same objective, the peer).
void BM_SolveOneFrame(benchmark::State& state) {
  std::vector<PoseProblem> frames;
  for (int i = 0; i < 51; ++i) frames.push_back(OneFrame(i));
  const SolverOptions o = Options(state.range(0), state.range(1));
  int i = 0;
  double iterations = 0, error = 0, n = 0;
  for (auto _ : state) {
    const auto r = SolveFrames(o, frames[i], nullptr);
    iterations += r[0].iterations;
    error += r[0].error;
    n += 1;
    i = (i + 1) % 51;
  }
  state.counters["iterations"] = iterations / n;
  state.counters["eq13_error"] = error / n;
}
BENCHMARK(BM_SolveOneFrame)
    ->ArgNames({"alternating", "backend"})
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({1, 0})
    ->Args({1, 1})
    ->Unit(benchmark::kMicrosecond);

// The whole 51-frame clip on 1 and 2 threads (default options).
void BM_SolveClip51(benchmark::State& state) {
  SolverOptions o;
  o.num_threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    SolverSummary summary;
    const auto r = SolveFrames(o, Clip(), &summary);
    benchmark::DoNotOptimize(r.data());
    state.counters["mean_eq13_error"] = summary.error_mean;
  }
}
BENCHMARK(BM_SolveClip51)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
