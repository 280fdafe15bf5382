#include "motionrecon/pose_solver.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <random>
#include <utility>

#include "camera_fit.h"
#include "cost_functions.h"
#include "damped_least_squares.h"
#include "frame_problem.h"
#include "motionrecon/bvh.h"
#include "motionrecon/forward_kinematics.h"
#include "motionrecon/status.h"
#include "packed_function.h"
#include "test_util.h"

namespace motionrecon {
namespace {

const char* const kFeatureNames[] = {
    "Hips",        "LeftUpLeg", "LeftLeg",      "LeftFoot",     "LeftToeBase", "RightUpLeg",
    "RightLeg",    "RightFoot", "RightToeBase", "Neck",         "Head",        "LeftArm",
    "LeftForeArm", "LeftHand",  "RightArm",     "RightForeArm", "RightHand",   "Head_End"};

// A synthetic video of a real clip: the truth is the reference with random
// increments, seen through a known camera.
struct Synthetic {
  SkeletonPtr skeleton;
  PoseProblem problem;
  std::vector<Camera> cameras;
  std::vector<std::vector<double>> truth_theta;
  std::vector<Quat> truth_root;
};

Synthetic MakeSynthetic(int num_frames, double perturbation, double noise, double missing, double focal,
                        unsigned seed) {
  static const Motion clip = ReadBvh(testing::DataPath("cmu_10_01_soccer_kick.bvh"));
  Synthetic s;
  s.skeleton = clip.skeleton_ptr();
  const Skeleton solver = WithoutRootTranslation(*s.skeleton);
  const int nj = s.skeleton->num_joints();
  PoseProblem& p = s.problem;
  p.skeleton = s.skeleton;
  for (const char* n : kFeatureNames) p.points.push_back(s.skeleton->PointIndex(n));
  p.num_frames = num_frames;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  FkWorkspace ws(solver);
  const int n = SolverDofCount(*s.skeleton);
  for (int f = 0; f < num_frames; ++f) {
    const int frame = 450 + 3 * f;  // around the kick
    const Quat* base = clip.frame_rotations(frame);
    p.reference.insert(p.reference.end(), base, base + nj);
    std::vector<double> theta(n);
    for (double& t : theta) t = perturbation * u(rng);
    PoseWithDofs(solver, Vec3(0.0), base, theta.data(), &ws);
    Camera cam;
    cam.rotation = Vec3(0.1 * u(rng), 1.4 + 0.05 * f, 0.05 * u(rng));  // side view, slowly panning
    cam.gamma = 2.2 + 0.1 * u(rng);
    cam.root_image = Vec2(0.1 * u(rng), 0.05 * u(rng));
    for (int point : p.points) {
      Vec2 img;
      EXPECT_TRUE(Project(cam, focal, ws.positions[point], &img));
      const bool drop = u(rng) < 2.0 * missing - 1.0;
      p.features.push_back(img.x + noise * gauss(rng));
      p.features.push_back(img.y + noise * gauss(rng));
      p.weights.push_back(drop ? 0.0 : 1.0);
    }
    s.cameras.push_back(cam);
    s.truth_theta.push_back(theta);
    s.truth_root.push_back(ws.local_rotations[0]);
  }
  return s;
}

// exp(r) * R_root: the root's orientation seen from the camera (gauge-free).
Quat SeenRoot(const Camera& c, const Quat& root) { return QuatExp(c.rotation) * root; }

TEST(PoseSolver, ZeroNoiseReachesExactFitAndRecoversTheCamera) {
  Synthetic s = MakeSynthetic(6, 0.15, 0.0, 0.0, kWeakPerspective, 1);
  SolverOptions o;
  o.prior_weight = 1e-8;
  o.function_tolerance = o.parameter_tolerance = 1e-14;
  SolverSummary summary;
  const auto results = SolveFrames(o, s.problem, &summary);
  for (int f = 0; f < s.problem.num_frames; ++f) {
    const FrameSolution& r = results[f];
    EXPECT_LT(r.error, 1e-10) << "frame " << f << " initial " << r.initial_error;
    EXPECT_GT(r.initial_error, 1e-3) << f;  // the reference alone does not fit
    EXPECT_LT(AngleBetween(SeenRoot(r.camera, r.root_rotation), SeenRoot(s.cameras[f], s.truth_root[f])), 0.1)
        << f;
    EXPECT_NEAR(r.camera.gamma / s.cameras[f].gamma, 1.0, 0.1) << f;
    EXPECT_EQ(r.initial_camera, InitialCamera::kPelvisAndHips);
  }
  EXPECT_EQ(summary.num_frames, 6);
  EXPECT_LT(summary.error_max, 1e-10);
}

TEST(PoseSolver, PerspectiveZeroNoise) {
  Synthetic s = MakeSynthetic(4, 0.15, 0.0, 0.0, 3.0, 2);
  SolverOptions o;
  o.prior_weight = 1e-8;
  o.function_tolerance = o.parameter_tolerance = 1e-14;
  o.focal_length = 3.0;
  const auto results = SolveFrames(o, s.problem, nullptr);
  for (const FrameSolution& r : results) EXPECT_LT(r.error, 1e-10);
}

TEST(PoseSolver, NoiseAndMissingFeaturesIncludingTheRoot) {
  const double sigma = 0.003;  // ~1.5 px on a 1000 px image
  Synthetic s = MakeSynthetic(8, 0.15, sigma, 0.15, kWeakPerspective, 3);
  // Drop the root feature in two frames.
  const size_t np = s.problem.points.size();
  s.problem.weights[2 * np] = 0.0;
  s.problem.weights[5 * np] = 0.0;
  SolverOptions alt;
  alt.prior_weight = 1e-4;
  SolverOptions joint = alt;
  joint.strategy = SolveStrategy::kJoint;
  const auto a = SolveFrames(alt, s.problem, nullptr);
  const auto j = SolveFrames(joint, s.problem, nullptr);
  for (int f = 0; f < s.problem.num_frames; ++f) {
    int present = 0;
    for (size_t k = 0; k < np; ++k) present += s.problem.weights[f * np + k] > 0.0;
    const double floor = 2.0 * present * sigma * sigma;  // expected eq. 13 of the truth
    EXPECT_LT(a[f].error, 2.0 * floor) << f;
    EXPECT_LT(a[f].error, 0.05 * a[f].initial_error) << f;
    EXPECT_NEAR(a[f].error, j[f].error, 0.25 * floor) << f;
    EXPECT_EQ((a[f].flags & kRootImageEstimated) != 0, s.problem.weights[f * np] == 0.0) << f;
  }
}

TEST(PoseSolver, DeterministicForAnyThreadCount) {
  Synthetic s = MakeSynthetic(7, 0.15, 0.002, 0.1, kWeakPerspective, 4);
  for (bool warm : {false, true}) {
    SolverOptions one;
    one.num_threads = 1;
    one.warm_start = warm;
    one.warm_start_chunk = 3;
    SolverOptions two = one;
    two.num_threads = 2;
    const auto a = SolveFrames(one, s.problem, nullptr);
    const auto b = SolveFrames(two, s.problem, nullptr);
    for (size_t f = 0; f < a.size(); ++f) {
      EXPECT_EQ(a[f].theta, b[f].theta) << f;
      EXPECT_EQ(a[f].camera.gamma, b[f].camera.gamma) << f;
      EXPECT_EQ(a[f].error, b[f].error) << f;
    }
  }
}

TEST(PoseSolver, FrameWithTooFewFeaturesKeepsTheReferenceAndInterpolatesTheCamera) {
  Synthetic s = MakeSynthetic(5, 0.1, 0.0, 0.0, kWeakPerspective, 5);
  const size_t np = s.problem.points.size();
  for (size_t k = 1; k < np; ++k) s.problem.weights[2 * np + k] = 0.0;  // frame 2: only the root
  SolverOptions o;
  const auto r = SolveFrames(o, s.problem, nullptr);
  EXPECT_TRUE(r[2].flags & kTooFewFeatures);
  EXPECT_EQ(r[2].theta, std::vector<double>(SolverDofCount(*s.skeleton), 0.0));
  EXPECT_NEAR(r[2].camera.gamma, 0.5 * (r[1].camera.gamma + r[3].camera.gamma), 1e-12);
  EXPECT_FALSE(r[1].flags & kTooFewFeatures);
}

TEST(PoseSolver, InvalidInputIsRejectedBeforeSolving) {
  Synthetic s = MakeSynthetic(2, 0.1, 0.0, 0.0, kWeakPerspective, 6);
  SolverOptions o;
  auto expect_error = [&](PoseProblem p, const SolverOptions& opts, const std::string& says) {
    try {
      SolveFrames(opts, p, nullptr);
      ADD_FAILURE() << says << ": accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  PoseProblem p = s.problem;
  p.features[3] = NAN;
  expect_error(p, o, "PoseProblem.features[frame 0, point 'LeftUpLeg']");
  p = s.problem;
  p.weights[4] = -1.0;
  expect_error(p, o, "PoseProblem.weights[frame 0");
  p = s.problem;
  std::fill(p.weights.begin(), p.weights.end(), 0.0);
  expect_error(p, o, "every feature of every frame is missing");
  p = s.problem;
  p.reference.pop_back();
  expect_error(p, o, "PoseProblem.reference");
  p = s.problem;
  p.points[1] = p.points[0];
  expect_error(p, o, "listed twice");
  SolverOptions bad = o;
  bad.focal_length = -1.0;
  expect_error(s.problem, bad, "SolverOptions.focal_length");
  bad = o;
  bad.prior_weight = NAN;
  expect_error(s.problem, bad, "SolverOptions.prior_weight");
  bad = o;
  bad.loss = RobustLoss::kHuber;
  bad.loss_scale = 0.0;
  expect_error(s.problem, bad, "SolverOptions.loss_scale");
}

TEST(PoseSolver, RobustLossResistsAnOutlier) {
  Synthetic s = MakeSynthetic(3, 0.1, 0.001, 0.0, kWeakPerspective, 7);
  const size_t np = s.problem.points.size();
  s.problem.features[(1 * np + 13) * 2] += 0.3;  // frame 1, LeftHand: a gross outlier
  SolverOptions plain, robust;
  plain.prior_weight = robust.prior_weight = 1e-2;
  robust.loss = RobustLoss::kCauchy;
  robust.loss_scale = 0.01;
  const auto a = SolveFrames(plain, s.problem, nullptr);
  const auto b = SolveFrames(robust, s.problem, nullptr);
  // The robust fit leaves the outlier unexplained instead of bending the
  // pose towards it, and changes little where there is no outlier.
  EXPECT_GT(b[1].error, a[1].error);
  EXPECT_GT(b[1].error, 0.5 * 0.3 * 0.3);
  for (int f : {0, 2}) EXPECT_NEAR(b[f].error, a[f].error, 0.2 * a[f].error + 1e-8) << f;
}

}  // namespace
}  // namespace motionrecon

namespace motionrecon {
namespace {

TEST(PoseSolver, DefaultToleranceReachesTheMinimumOfTightOnes) {
  // A start far above the optimum must not end the solve on one slow step
  // (a function tolerance relative to the starting cost did: +20% in eq. 5).
  // Missing features include the root's, so 6-parameter cameras take part.
  for (auto [missing, seed] : {std::pair{0.0, 12u}, std::pair{0.25, 3u}, std::pair{0.25, 7u}}) {
    Synthetic s = MakeSynthetic(4, 0.3, 0.003, missing, 2.0, seed);
    SolverOptions loose, tight;
    tight.backend = SolverBackend::kCeresProblem;
    tight.function_tolerance = tight.parameter_tolerance = 1e-14;
    tight.gradient_tolerance = 1e-16;
    const auto a = SolveFrames(loose, s.problem, nullptr);
    const auto b = SolveFrames(tight, s.problem, nullptr);
    for (size_t f = 0; f < a.size(); ++f) {
      EXPECT_NEAR(a[f].objective, b[f].objective, 1e-3 * b[f].objective) << "seed " << seed << " frame " << f;
    }
  }
}

TEST(PoseSolver, EveryJacobianStaysInsideItsEnvelope) {
  // The dense solver's packed unknowns promise a sparsity envelope (damped_least_squares.h):
  // every packed Jacobian must fit it. Missing features (the root's too: 6-parameter
  // cameras), the body and/or the camera free, the initial camera's torso-only problems,
  // every loss, perspective and weak perspective; at the start and away from it.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  int checked = 0;
  for (double focal : {kWeakPerspective, 2.0}) {
    for (auto [missing, seed] : {std::pair{0.0, 1u}, std::pair{0.4, 2u}, std::pair{0.6, 3u}}) {
      Synthetic s = MakeSynthetic(3, 0.2, 0.003, missing, focal, seed);
      for (auto loss : {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kCauchy}) {
        SolverOptions o;
        o.focal_length = focal;
        o.loss = loss;
        const internal::Shared sh(o, s.problem);
        std::vector<int> every(s.problem.points.size());
        for (size_t k = 0; k < every.size(); ++k) every[k] = static_cast<int>(k);
        const std::vector<int>& all = every;
        for (int f = 0; f < s.problem.num_frames; ++f) {
          for (const std::vector<int>* slots : {&all, &sh.torso_slots}) {
            internal::FrameProblem fp(sh, f, *slots, slots == &all);
            fp.SetCamera(s.cameras[f]);
            for (double& t : fp.theta) t = u(rng);
            for (auto [body, camera] :
                 {std::pair{true, true}, std::pair{true, false}, std::pair{false, true}}) {
              internal::PackedFunction fn(&fp, body, camera);
              const int m = fn.NumResiduals(), n = fn.NumParameters();
              if (m == 0 || n == 0) continue;
              std::vector<double> x(n), r(m), jac(static_cast<size_t>(m) * n);
              fn.Pack(x.data());
              const std::vector<int> env = fn.Envelope();
              for (int trial = 0; trial < 2; ++trial) {
                ASSERT_TRUE(fn.Evaluate(x.data(), r.data(), jac.data()));
                EXPECT_EQ(internal::EnvelopeViolation(jac.data(), m, n, env.data()), "")
                    << "focal " << focal << " missing " << missing << " frame " << f << " body " << body
                    << " camera " << camera;
                ++checked;
                for (double& v : x) v += 0.02 * u(rng);
              }
            }
          }
        }
      }
    }
  }
  EXPECT_GT(checked, 300);
}

// The camera-only fits (camera_fit.h) on the problems of EveryJacobianStaysInsideItsEnvelope:
// calls fn(shared, frame, camera, theta, positions, slots, label) for each, with the points'
// positions at theta and every slot of the problem.
template <typename Fn>
void ForEachCameraFitCase(Fn fn) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  for (double focal : {kWeakPerspective, 2.0}) {
    for (auto [missing, seed] : {std::pair{0.0, 1u}, std::pair{0.4, 3u}}) {
      Synthetic s = MakeSynthetic(3, 0.2, 0.003, missing, focal, seed);
      // Frame 1 without its root feature (Hips, slot 0): its image is two more unknowns.
      if (missing > 0.0) s.problem.weights[s.problem.points.size()] = 0.0;
      for (auto loss : {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kCauchy}) {
        SolverOptions o;
        o.focal_length = focal;
        o.loss = loss;
        o.loss_scale = 0.005;
        const internal::Shared sh(o, s.problem);
        for (int f = 0; f < s.problem.num_frames; ++f) {
          std::vector<double> theta(sh.num_dofs);
          for (double& t : theta) t = u(rng);
          Camera start = s.cameras[f];
          start.rotation += Vec3(u(rng), u(rng), u(rng));
          start.gamma *= 1.0 + u(rng);
          start.root_image += Vec2(0.1 * u(rng), 0.1 * u(rng));
          std::vector<Vec3> positions;
          internal::FramePointPositions(sh, f, theta.data(), &positions);
          std::vector<int> all(sh.problem.points.size());
          for (size_t k = 0; k < all.size(); ++k) all[k] = static_cast<int>(k);
          fn(sh, f, start, theta, positions, all,
             "focal " + std::to_string(focal) + " missing " + std::to_string(missing) + " loss " +
                 std::to_string(static_cast<int>(loss)) + " frame " + std::to_string(f));
        }
      }
    }
  }
}

TEST(PoseSolver, CameraFitJacobianMatchesFiniteDifferences) {
  int checked = 0, without_root = 0;
  ForEachCameraFitCase([&](const internal::Shared& sh, int f, const Camera& cam, const std::vector<double>&,
                           const std::vector<Vec3>& positions, const std::vector<int>& all,
                           const std::string& label) {
    const internal::CameraFit fit(sh, f, all, positions.data());
    const int m = fit.NumResiduals(), n = fit.NumParameters();
    without_root += n == 6;
    std::vector<double> x(n), r(m), jac(static_cast<size_t>(m) * n), rp(m), rm(m);
    fit.Pack(cam, x.data());
    ASSERT_TRUE(fit.Evaluate(x.data(), r.data(), jac.data())) << label;
    for (int k = 0; k < n; ++k) {
      const double h = 1e-6 * std::max(1.0, std::abs(x[k]));
      std::vector<double> xp = x, xm = x;
      xp[k] += h, xm[k] -= h;
      ASSERT_TRUE(fit.Evaluate(xp.data(), rp.data(), nullptr));
      ASSERT_TRUE(fit.Evaluate(xm.data(), rm.data(), nullptr));
      double scale = 1.0;
      for (int i = 0; i < m; ++i) scale = std::max(scale, std::abs(jac[i * n + k]));
      for (int i = 0; i < m; ++i) {
        EXPECT_NEAR(jac[i * n + k], (rp[i] - rm[i]) / (2.0 * h), 1e-6 * scale)
            << label << " residual " << i << " unknown " << k;
      }
      ++checked;
    }
  });
  EXPECT_GT(checked, 100);
  EXPECT_GT(without_root, 0);  // the root's image as unknowns was checked too
}

TEST(PoseSolver, CameraFitTakesTheFrameProblemsSteps) {
  // The fast camera fit and the frame problem's dense solve of the camera alone: the same
  // objective, the same iterates (to rounding), the same eq. 13, on the frame's own points
  // and on the initial camera's torso points.
  int compared = 0;
  ForEachCameraFitCase([&](const internal::Shared& sh, int f, const Camera& cam,
                           const std::vector<double>& theta, const std::vector<Vec3>& positions,
                           const std::vector<int>& all, const std::string& label) {
    for (const std::vector<int>* slots : {&all, &sh.torso_slots}) {
      std::vector<Vec3> used;
      for (int k : *slots) used.push_back(positions[k]);
      internal::FrameProblem fp(sh, f, *slots, false);
      fp.theta = theta;
      fp.SetCamera(cam);
      const internal::CameraFit fit(sh, f, *slots, used.data());
      const Camera held = fit.Held(cam);
      EXPECT_NEAR(fit.Objective(held), fp.PackedObjective(false), 1e-12 * fp.PackedObjective(false)) << label;
      EXPECT_NEAR(fit.Eq13(held), fp.Eq13(), 1e-12 * fp.Eq13()) << label;
      int it_fp = 0, it_fit = 0;
      bool conv_fp = false, conv_fit = false;
      const bool ok_fp = fp.DenseSolve(false, true, &it_fp, &conv_fp);
      Camera solved = held;
      const bool ok_fit = fit.Solve(&solved, &it_fit, &conv_fit);
      ASSERT_EQ(ok_fp, ok_fit) << label;
      if (!ok_fp) continue;
      EXPECT_EQ(it_fp, it_fit) << label;
      EXPECT_EQ(conv_fp, conv_fit) << label;
      const Camera ref = fp.GetCamera();
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(solved.rotation[k], ref.rotation[k], 1e-9) << label;
      EXPECT_NEAR(solved.gamma, ref.gamma, 1e-9 * ref.gamma) << label;
      EXPECT_NEAR(solved.root_image.x, ref.root_image.x, 1e-9) << label;
      EXPECT_NEAR(solved.root_image.y, ref.root_image.y, 1e-9) << label;
      EXPECT_NEAR(fit.Objective(solved), fp.PackedObjective(false), 1e-9 * fp.PackedObjective(false) + 1e-300)
          << label;
      ++compared;
    }
  });
  EXPECT_GT(compared, 60);
}

TEST(PoseSolver, GivenTorsoPointsStartTheCamera) {
  // Paper 5.3's camera from the points the problem names: the hips and the pelvis by default
  // (CMU names), or others (a rig's own); a torso point that is no feature is refused.
  Synthetic s = MakeSynthetic(3, 0.15, 0.0, 0.0, kWeakPerspective, 4);
  SolverOptions o;
  o.max_iterations = 1;
  const auto by_names = SolveFrames(o, s.problem, nullptr);
  PoseProblem given = s.problem;
  const int hips = s.skeleton->PointIndex("Hips");
  given.torso_points = {hips, s.skeleton->PointIndex("LeftUpLeg"), s.skeleton->PointIndex("RightUpLeg")};
  const auto same = SolveFrames(o, given, nullptr);
  // Other points (the arms and the head): another start.
  given.torso_points = {hips, s.skeleton->PointIndex("LeftArm"), s.skeleton->PointIndex("Head")};
  const auto other = SolveFrames(o, given, nullptr);
  for (size_t f = 0; f < by_names.size(); ++f) {
    EXPECT_EQ(same[f].initial_error, by_names[f].initial_error);
    EXPECT_EQ(same[f].initial_camera_value.gamma, by_names[f].initial_camera_value.gamma);
    EXPECT_GT(std::abs(other[f].initial_camera_value.gamma - by_names[f].initial_camera_value.gamma), 0.01);
  }
  o.estimate_focal_length = true;  // the focal search's sub-problems keep them
  EXPECT_NO_THROW(SolveFrames(o, given, nullptr));
  given.torso_points.push_back(s.skeleton->PointIndex("Head_End") + 1000);
  EXPECT_THROW(SolveFrames(o, given, nullptr), InvalidArgument);
}

TEST(PoseSolver, GivenStartsResumeASolve) {
  Synthetic s = MakeSynthetic(4, 0.15, 0.002, 0.0, 2.0, 8);
  SolverOptions o;
  o.focal_length = 2.0;
  const auto first = SolveFrames(o, s.problem, nullptr);
  PoseProblem again = s.problem;
  for (const FrameSolution& r : first) {
    again.initial_cameras.push_back(r.camera);
    again.initial_theta.insert(again.initial_theta.end(), r.theta.begin(), r.theta.end());
  }
  const auto resumed = SolveFrames(o, again, nullptr);
  for (size_t f = 0; f < first.size(); ++f) {
    EXPECT_EQ(resumed[f].initial_camera, InitialCamera::kGiven);
    EXPECT_LE(resumed[f].objective, first[f].objective * (1.0 + 1e-9));  // starts at the optimum
    EXPECT_LT(resumed[f].iterations, first[f].iterations);
  }
  again.initial_theta.pop_back();
  EXPECT_THROW(SolveFrames(o, again, nullptr), InvalidArgument);
}

TEST(PoseSolver, AGivenStartThatCannotSolveFallsBackToTheFramesOwnCamera) {
  // A given camera so close (gamma 0.01 at focal length 2) that the body is behind it: the
  // solve from it fails, and the frame is solved again from paper 5.3's camera, as if no camera
  // had been given (a fuzzer found the given start's failure reported with an infinite error).
  Synthetic s = MakeSynthetic(3, 0.15, 0.002, 0.0, 2.0, 9);
  SolverOptions o;
  o.focal_length = 2.0;
  for (SolveStrategy strategy : {SolveStrategy::kJoint, SolveStrategy::kCameraOnly}) {
    o.strategy = strategy;
    const auto own = SolveFrames(o, s.problem, nullptr);
    PoseProblem given = s.problem;
    for (const FrameSolution& r : own) given.initial_cameras.push_back(r.camera);
    given.initial_cameras[1].gamma = 0.01;
    const auto got = SolveFrames(o, given, nullptr);
    EXPECT_EQ(got[0].initial_camera, InitialCamera::kGiven);
    EXPECT_EQ(got[1].initial_camera, own[1].initial_camera);
    EXPECT_FALSE(got[1].flags & kSolverFailure);
    EXPECT_TRUE(std::isfinite(got[1].error));
    EXPECT_NEAR(got[1].error, own[1].error, 1e-9 + 1e-6 * own[1].error);
  }
}

TEST(PoseSolver, CameraOnlyKeepsTheBodyAndFitsTheCamera) {
  Synthetic s = MakeSynthetic(4, 0.15, 0.0, 0.0, kWeakPerspective, 5);
  SolverOptions o;
  o.strategy = SolveStrategy::kCameraOnly;
  for (SolverBackend backend : {SolverBackend::kDenseLm, SolverBackend::kCeresProblem}) {
    o.backend = backend;
    const auto r = SolveFrames(o, s.problem, nullptr);
    SolverOptions joint;
    const auto full = SolveFrames(joint, s.problem, nullptr);
    for (size_t f = 0; f < r.size(); ++f) {
      for (double t : r[f].theta) EXPECT_EQ(t, 0.0);
      EXPECT_TRUE(r[f].flags & kConverged);
      EXPECT_LE(r[f].error, r[f].initial_error + 1e-15);  // the camera fit can only help
      EXPECT_GT(r[f].error, full[f].error);               // but the perturbed body is not fitted
    }
  }
}

TEST(PoseSolver, CameraOnlyGivesTheFrameProblemsSolution) {
  // The dense backend's camera_only frames (camera_fit.h) against the Ceres backend's (the
  // frame problem's path): the same initial error (at the reference pose, also with a start
  // theta), the same flags, error and objective (prior included), with the root's feature
  // missing in one frame and no feature at all in another.
  Synthetic s = MakeSynthetic(5, 0.15, 0.002, 0.0, 2.0, 12);
  const size_t np = s.problem.points.size();
  s.problem.weights[1 * np] = 0.0;  // frame 1 without its root feature (Hips, slot 0)
  for (size_t k = 0; k < np; ++k) s.problem.weights[3 * np + k] = 0.0;  // frame 3 without any
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  const int n = SolverDofCount(*s.skeleton);
  for (bool warm : {false, true}) {
    PoseProblem p = s.problem;
    if (warm) {
      p.initial_theta.resize(static_cast<size_t>(p.num_frames) * n);
      for (double& t : p.initial_theta) t = u(rng);
    }
    std::vector<std::vector<FrameSolution>> results;
    for (SolverBackend backend : {SolverBackend::kDenseLm, SolverBackend::kCeresProblem}) {
      SolverOptions o;
      o.strategy = SolveStrategy::kCameraOnly;
      o.backend = backend;
      o.focal_length = 2.0;
      o.prior_weight = 1e-2;
      o.function_tolerance = 1e-12;
      o.parameter_tolerance = 1e-12;
      results.push_back(SolveFrames(o, p, nullptr));
    }
    for (int f = 0; f < p.num_frames; ++f) {
      const FrameSolution &a = results[0][f], &b = results[1][f];
      const std::string at = std::string(warm ? "warm" : "cold") + " frame " + std::to_string(f);
      EXPECT_NEAR(a.initial_error, b.initial_error, 1e-12 * (1.0 + b.initial_error)) << at;
      EXPECT_EQ(a.flags & (kRootImageEstimated | kTooFewFeatures | kSolverFailure),
                b.flags & (kRootImageEstimated | kTooFewFeatures | kSolverFailure))
          << at;
      EXPECT_EQ(a.theta, b.theta) << at;
      if (f == 3) continue;  // (no feature: nothing solved)
      EXPECT_TRUE(a.flags & kConverged) << at;
      EXPECT_NEAR(a.error, b.error, 1e-6 * b.error + 1e-14) << at;
      EXPECT_NEAR(a.objective, b.objective, 1e-6 * b.objective + 1e-14) << at;
    }
    EXPECT_TRUE(results[0][1].flags & kRootImageEstimated);
  }
}

TEST(PoseSolver, AllBackendsAgree) {
  Synthetic s = MakeSynthetic(3, 0.15, 0.002, 0.0, kWeakPerspective, 9);
  const SolverBackend backends[] = {SolverBackend::kDenseLm, SolverBackend::kCeresProblem};
  for (auto loss : {RobustLoss::kNone, RobustLoss::kHuber}) {
    std::vector<std::vector<FrameSolution>> results;
    for (SolverBackend backend : backends) {
      SolverOptions o;
      o.backend = backend;
      o.function_tolerance = 1e-12;
      o.parameter_tolerance = 1e-12;
      o.loss = loss;
      results.push_back(SolveFrames(o, s.problem, nullptr));
    }
    for (size_t b = 1; b < results.size(); ++b) {
      for (size_t f = 0; f < results[0].size(); ++f) {
        const FrameSolution &x = results[0][f], &y = results[b][f];
        EXPECT_NEAR(x.error, y.error, 1e-3 * y.error + 1e-12) << "backend " << b << " frame " << f;
        EXPECT_NEAR(x.objective, y.objective, 1e-6 * y.objective) << "backend " << b << " frame " << f;
        EXPECT_TRUE(x.flags & kConverged);
      }
    }
  }
}

}  // namespace
}  // namespace motionrecon

namespace motionrecon {
namespace {

TEST(PoseSolver, EstimatesTheFocalLength) {
  Synthetic s = MakeSynthetic(8, 0.15, 0.0, 0.0, 2.0, 10);
  SolverOptions o;
  o.prior_weight = 1e-6;
  o.estimate_focal_length = true;
  SolverSummary summary;
  const auto r = SolveFrames(o, s.problem, &summary);
  EXPECT_NEAR(summary.focal_length, 2.0, 0.2);
  for (const auto& f : r) EXPECT_LT(f.error, 1e-6);
  Synthetic weak = MakeSynthetic(8, 0.15, 0.0, 0.0, kWeakPerspective, 11);
  SolveFrames(o, weak.problem, &summary);
  EXPECT_GT(summary.focal_length, 20.0);  // weak perspective or a very long lens
  SolverOptions bad = o;
  bad.focal_search_min = 0.0;
  EXPECT_THROW(SolveFrames(bad, s.problem, nullptr), InvalidArgument);
}

}  // namespace
}  // namespace motionrecon
