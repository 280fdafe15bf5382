// Forward kinematics kernels on the shipped CMU skeleton (31 joints + 7 End
// Sites, 40 DOF): one pose, a 1000-frame motion, and FK + Jacobian.
// Run through benchmarks/run_fk_benchmarks.py, which sets the output file
// and puts these numbers next to Pinocchio's.
#include <benchmark/benchmark.h>

#include <numeric>

#include "motionrecon/bvh.h"
#include "motionrecon/forward_kinematics.h"

namespace {

using namespace motionrecon;

const Motion& Clip() {
  static const Motion m = ReadBvh(std::string(MOTIONRECON_DATA_DIR) + "/mocap/cmu_10_01_soccer_kick.bvh");
  return m;
}

void BM_FkOnePose(benchmark::State& state) {
  const Motion& m = Clip();
  FkWorkspace ws(m.skeleton());
  int f = 1;
  for (auto _ : state) {
    ForwardKinematics(m.skeleton(), m.root_position(f), m.frame_rotations(f), &ws);
    benchmark::DoNotOptimize(ws.positions.data());
    f = f % 700 + 1;
  }
}
BENCHMARK(BM_FkOnePose);

void BM_FkMotion1000Frames(benchmark::State& state) {
  const Motion m = Clip().Slice(1, 801).Resample(160.0).Slice(0, 1000);
  std::vector<double> out(static_cast<size_t>(m.num_frames()) * m.skeleton().num_points() * 3);
  for (auto _ : state) {
    ForwardKinematicsMotion(m, out.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["frames"] = m.num_frames();
}
BENCHMARK(BM_FkMotion1000Frames)->Unit(benchmark::kMicrosecond);

// FK + the world axis of every DOF: the same information as Pinocchio's
// computeJointJacobians (a 6 x nv joint Jacobian per joint is implied).
void BM_FkPlusDofAxes(benchmark::State& state) {
  const Motion& m = Clip();
  const Skeleton& s = m.skeleton();
  FkWorkspace ws(s);
  std::vector<double> theta(s.dof_map().num_dofs(), 0.01);
  int f = 1;
  for (auto _ : state) {
    PoseWithDofs(s, m.root_position(f), m.frame_rotations(f), theta.data(), &ws);
    DofAxes(s, theta.data(), &ws);
    benchmark::DoNotOptimize(ws.dof_axes.data());
    f = f % 700 + 1;
  }
}
BENCHMARK(BM_FkPlusDofAxes);

// FK + the dense 3P x 40 point Jacobian, for P = all 38 points (arg 0) or the
// 17 joints a 2D detector typically gives (arg 1).
void BM_FkPlusPointJacobian(benchmark::State& state) {
  const Motion& m = Clip();
  const Skeleton& s = m.skeleton();
  FkWorkspace ws(s);
  std::vector<int> points;
  if (state.range(0) == 0) {
    points.resize(s.num_points());
    std::iota(points.begin(), points.end(), 0);
  } else {
    for (const char* n : {"Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg",
                          "RightFoot", "RightToeBase", "Neck", "Head", "LeftArm", "LeftForeArm", "LeftHand",
                          "RightArm", "RightForeArm", "RightHand"}) {
      points.push_back(s.PointIndex(n));
    }
  }
  const int nd = s.dof_map().num_dofs();
  std::vector<double> theta(nd, 0.01), pos(points.size() * 3), jac(points.size() * 3 * nd);
  int f = 1;
  for (auto _ : state) {
    PointJacobian(s, m.root_position(f), m.frame_rotations(f), theta.data(), points.data(),
                  static_cast<int>(points.size()), &ws, pos.data(), jac.data());
    benchmark::DoNotOptimize(jac.data());
    f = f % 700 + 1;
  }
  state.counters["points"] = static_cast<double>(points.size());
}
BENCHMARK(BM_FkPlusPointJacobian)->Arg(0)->Arg(1);

}  // namespace

BENCHMARK_MAIN();
