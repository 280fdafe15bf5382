// libFuzzer target: the C++ entry points that take arrays — the per-frame solve, the
// whole-clip solve and the multilevel B-spline fit — on small problems whose every number
// comes from the fuzzer (NaN, infinities and absurd magnitudes included). Each must return
// or throw InvalidArgument before Ceres sees the data; a crash, a Ceres CHECK, another
// exception or a sanitizer report is a bug.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <vector>

#include "fuzz_input.h"
#include "motionrecon/clip_solver.h"
#include "motionrecon/multilevel_bspline.h"
#include "motionrecon/pose_solver.h"
#include "motionrecon/status.h"

namespace {
using namespace motionrecon;

// A chain of ball joints with a root that translates, and two End Sites.
SkeletonPtr TestSkeleton() {
  static const SkeletonPtr s = [] {
    const std::vector<Channel> ball = {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
    std::vector<Channel> root = {Channel::kXposition, Channel::kYposition, Channel::kZposition};
    root.insert(root.end(), ball.begin(), ball.end());
    std::vector<JointSpec> joints = {{"Hips", -1, Vec3(0.0), root},
                                     {"LeftUpLeg", 0, Vec3(0.1, 0.0, 0.0), ball},
                                     {"LeftLeg", 1, Vec3(0.0, -0.4, 0.0), ball},
                                     {"RightUpLeg", 0, Vec3(-0.1, 0.0, 0.0), ball},
                                     {"Spine", 0, Vec3(0.0, 0.3, 0.0), ball}};
    std::vector<EndSite> ends = {{"LeftLeg_End", 2, Vec3(0.0, -0.4, 0.0)},
                                 {"Spine_End", 4, Vec3(0.0, 0.3, 0.0)}};
    return std::make_shared<const Skeleton>(joints, ends);
  }();
  return s;
}

// A solve that returns must return numbers: a NaN or infinity let through is a bug.
void Finite(double v) {
  if (!std::isfinite(v)) std::abort();
}

Quat AnyQuat(fuzz::Input& in) {
  if (in.Byte() < 200) return IdentityQuat();
  return Quat(in.Double(2.0), in.Double(2.0), in.Double(2.0), in.Double(2.0));  // maybe not unit, maybe NaN
}

std::vector<int> Points(fuzz::Input& in, int total, int* count) {
  *count = in.Int(0, total);
  std::vector<int> p;
  for (int i = 0; i < *count; ++i) p.push_back(in.Byte() < 240 ? i : in.Int(-2, total + 1));  // sometimes bad
  return p;
}

void PoseSolve(fuzz::Input& in) {
  PoseProblem prob;
  prob.skeleton = TestSkeleton();
  const int np = prob.skeleton->num_points();
  int p = 0;
  prob.points = Points(in, np, &p);
  prob.num_frames = in.Int(0, 4);
  const int f = prob.num_frames, j = prob.skeleton->num_joints();
  const int quats = in.Byte() < 250 ? f * j : in.Int(0, 3 * j);
  for (int i = 0; i < quats; ++i) prob.reference.push_back(AnyQuat(in));
  for (int i = 0; i < f * p * 2; ++i) prob.features.push_back(in.Double(1.5));
  for (int i = 0; i < f * p; ++i) prob.weights.push_back(in.Byte() < 230 ? 1.0 : in.Double(2.0));
  if (in.Byte() > 200) {
    for (int i = 0; i < f; ++i)
      prob.initial_cameras.push_back(
          {Vec3(in.Double(4), in.Double(4), in.Double(4)), in.Double(10), Vec2(in.Double(1), in.Double(1))});
  }
  SolverOptions o;
  o.prior_weight = in.Byte() < 200 ? 1e-3 : in.Double(1.0);
  o.loss = static_cast<RobustLoss>(in.Int(0, 2));
  o.loss_scale = in.Byte() < 200 ? 0.02 : in.Double(1.0);
  o.focal_length = in.Byte() < 128 ? kWeakPerspective : in.Double(10.0);
  o.estimate_focal_length = in.Byte() > 220;
  o.strategy = static_cast<SolveStrategy>(in.Int(0, 2));
  o.max_iterations = in.Int(-1, 20);
  o.max_rounds = in.Int(-1, 5);
  o.num_threads = in.Int(-1, 2);
  o.warm_start = in.Byte() > 128;
  o.warm_start_chunk = in.Int(-1, 4);
  try {
    SolverSummary summary;
    for (const FrameSolution& r : SolveFrames(o, prob, &summary)) {
      for (double v : r.theta) Finite(v);
      Finite(r.camera.gamma), Finite(r.camera.rotation.x), Finite(r.camera.root_image.x), Finite(r.error);
    }
  } catch (const InvalidArgument&) {
  }
}

void ClipSolve(fuzz::Input& in) {
  ClipProblem prob;
  prob.skeleton = TestSkeleton();
  const int np = prob.skeleton->num_points();
  int p = 0;
  prob.points = Points(in, np, &p);
  prob.num_frames = in.Int(0, 5);
  prob.frame_time = in.Byte() < 220 ? 0.04 : in.Double(1.0);
  prob.focal_length = in.Byte() < 128 ? kWeakPerspective : in.Double(10.0);
  const int f = prob.num_frames, j = prob.skeleton->num_joints();
  const int nd = SolverDofCount(*prob.skeleton);
  for (int i = 0; i < f * j; ++i) prob.reference.push_back(AnyQuat(in));
  for (int i = 0; i < f * p * 2; ++i) prob.features.push_back(in.Double(1.5));
  for (int i = 0; i < f * p; ++i) prob.weights.push_back(in.Byte() < 230 ? 1.0 : in.Double(2.0));
  const int thetas = in.Byte() < 250 ? f * nd : in.Int(0, 2 * f * nd + 1);
  for (int i = 0; i < thetas; ++i) prob.theta.push_back(in.Byte() < 200 ? 0.0 : in.Double(4.0));
  for (int i = 0; i < f; ++i) {
    prob.cameras.push_back({Vec3(in.Double(4), in.Double(4), in.Double(4)),
                            in.Byte() < 200 ? 3.0 : in.Double(10), Vec2(in.Double(1), in.Double(1))});
  }
  for (int i = 0; i < 3 * f; ++i) prob.root_positions.push_back(in.Double(5.0));
  const int nc = in.Int(0, 2);
  for (int c = 0; c < nc; ++c) {
    prob.contacts.push_back({in.Int(-1, np), in.Int(-1, f), in.Int(-1, f), in.Double(1.0)});
  }
  ClipSolverOptions o;
  o.backend = static_cast<ClipBackend>(in.Int(0, 1));
  o.max_iterations = in.Int(-1, 4);
  o.linear_iterations = in.Int(-1, 4);
  if (in.Byte() > 200) o.prior_weight = in.Double(1.0);
  if (in.Byte() > 200) o.feature_sigma = in.Double(0.1);
  if (in.Byte() > 200) o.pose_accel_sigma = in.Double(100.0);
  if (in.Byte() > 200) o.contact_sigma = in.Double(0.1);
  if (in.Byte() > 200) o.loss_scale = in.Double(0.1);
  try {
    const ClipResult r = SolveClip(o, prob);
    for (double v : r.theta) Finite(v);
    for (double v : r.root_positions) Finite(v);
    for (double v : r.anchors) Finite(v);
    for (const Camera& c : r.cameras) Finite(c.gamma), Finite(c.rotation.y), Finite(c.root_image.y);
  } catch (const InvalidArgument&) {
  } catch (const Error&) {  // the solve failing cleanly on valid data (MotionreconError in Python)
  }
}

void SplineFit(fuzz::Input& in) {
  const int k = in.Int(0, 12), c = in.Int(0, 3);
  std::vector<double> t, v, w;
  double last = 0.0;
  for (int i = 0; i < k; ++i) {
    last += in.Byte() < 240 ? 0.1 * in.Int(0, 3) : in.Double(1.0);
    t.push_back(last);
  }
  for (int i = 0; i < k * c; ++i) v.push_back(in.Double(10.0));
  const bool weighted = in.Byte() > 128;
  for (int i = 0; i < k; ++i) w.push_back(in.Byte() < 230 ? 1.0 : in.Double(2.0));
  MultilevelBSpline::Options o;
  o.knot_spacing = in.Byte() < 200 ? 0.1 * in.Int(1, 5) : in.Double(2.0);
  o.method = static_cast<MultilevelBSpline::Method>(in.Int(0, 1));
  if (in.Byte() > 220) o.start = in.Double(1.0);
  if (in.Byte() > 220) o.end = in.Double(3.0);
  try {
    const MultilevelBSpline s =
        MultilevelBSpline::Fit(t.data(), k, v.data(), c, weighted ? w.data() : nullptr, o);
    std::vector<double> at = {s.start(), 0.5 * (s.start() + s.end()), s.end(), in.Double(3.0)};
    std::vector<double> out(at.size() * static_cast<size_t>(s.num_channels()));
    s.Evaluate(at.data(), static_cast<int>(at.size()), out.data());
    for (double v : out) Finite(v);
  } catch (const InvalidArgument&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fuzz::Input in(data, size);
  switch (in.Int(0, 2)) {
    case 0:
      PoseSolve(in);
      break;
    case 1:
      ClipSolve(in);
      break;
    default:
      SplineFit(in);
  }
  return 0;
}
