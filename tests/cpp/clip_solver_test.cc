// The whole-clip solve: finite-difference checks of every analytic Jacobian
// of its costs (clip_costs.h), and the solver's validation and behaviour.
#include "motionrecon/clip_solver.h"

#include <gtest/gtest.h>

#include <random>

#include "clip_costs.h"
#include "clip_lm_solver.h"
#include "cost_functions.h"
#include "gradient_check.h"
#include "motionrecon/bvh.h"
#include "motionrecon/status.h"
#include "test_util.h"

namespace motionrecon {
namespace {

using testing::ExpectGradientsMatch;

TEST(ClipCosts, InverseRightJacobianInvertsTheRightJacobian) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (double scale : {1e-9, 1e-4, 0.5, 2.0, 3.1}) {
    const Vec3 phi = scale * glm::normalize(Vec3(u(rng), u(rng), u(rng)));
    const Mat3 product = InverseRightJacobian(phi) * RightJacobian(phi);
    for (int c = 0; c < 3; ++c) {
      for (int r = 0; r < 3; ++r) EXPECT_NEAR(product[c][r], c == r ? 1.0 : 0.0, 1e-12) << scale;
    }
  }
}

TEST(ClipCosts, CameraRollGradientAndValue) {
  CameraRollCost cost(2.0);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (int trial = 0; trial < 10; ++trial) {
    const double r[3] = {u(rng), u(rng), u(rng)};
    ExpectGradientsMatch(cost, {r}, "roll " + std::to_string(trial));
  }
  // A camera rolled by 0.1 rad about its viewing axis (z) has roll sin(0.1); a pan (about
  // y) and a tilt (about x) have none.
  for (const auto& [axis, expected] :
       {std::pair<Vec3, double>{Vec3(0, 0, 1), std::sin(0.1)}, {Vec3(0, 1, 0), 0.0}, {Vec3(1, 0, 0), 0.0}}) {
    const Vec3 v = 0.1 * axis;
    const double r[3] = {v.x, v.y, v.z};
    const double* p[1] = {r};
    double res;
    ASSERT_TRUE(cost.Evaluate(p, &res, nullptr));
    EXPECT_NEAR(std::abs(res), 2.0 * std::abs(expected), 1e-12);
  }
}

TEST(ClipCosts, CameraTiltRateGradientAndValue) {
  CameraTiltRateCost cost(2.0);
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (int trial = 0; trial < 10; ++trial) {
    const double r0[3] = {u(rng), u(rng), u(rng)}, r1[3] = {u(rng), u(rng), u(rng)};
    ExpectGradientsMatch(cost, {r0, r1}, "tilt rate " + std::to_string(trial));
  }
  // Tilting by 0.1 rad (about the camera's x axis) changes the pitch's sine by sin(0.1);
  // panning (about y) and rolling (about z) a level camera change nothing.
  for (const auto& [axis, expected] :
       {std::pair<Vec3, double>{Vec3(1, 0, 0), std::sin(0.1)}, {Vec3(0, 1, 0), 0.0}, {Vec3(0, 0, 1), 0.0}}) {
    const Vec3 v = 0.1 * axis;
    const double r0[3] = {0.0, 0.0, 0.0}, r1[3] = {v.x, v.y, v.z};
    const double* p[2] = {r0, r1};
    double res;
    ASSERT_TRUE(cost.Evaluate(p, &res, nullptr));
    EXPECT_NEAR(std::abs(res), 2.0 * std::abs(expected), 1e-12);
  }
}

TEST(ClipCosts, CameraHeadingRateGradientAndValue) {
  CameraHeadingRateCost cost(2.0);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  // Cameras up to 1.2 rad (69 degrees) from level, any heading and roll (the heading turns
  // infinitely fast as the viewing axis nears the vertical, where numeric derivatives fail).
  auto camera = [&](double* r) {
    const Vec3 v = QuatLog(QuatExp(Vec3(0.0, 2.0 * u(rng), 0.0)) * QuatExp(Vec3(0.8 * u(rng), 0.0, 0.0)) *
                           QuatExp(Vec3(0.0, 0.0, u(rng))));
    r[0] = v.x;
    r[1] = v.y;
    r[2] = v.z;
  };
  for (int trial = 0; trial < 10; ++trial) {
    double r0[3], r1[3];
    camera(r0);
    camera(r1);
    // Central differences on both blocks (Ceres' checker, at its relative step, is off by up
    // to 1e-4 here where the analytic Jacobian agrees with these to 1e-9).
    const double* at[2] = {r0, r1};
    double res, j0[3], j1[3];
    double* jac[2] = {j0, j1};
    ASSERT_TRUE(cost.Evaluate(at, &res, jac));
    for (int b = 0; b < 2; ++b) {
      for (int k = 0; k < 3; ++k) {
        double plus[2][3] = {{r0[0], r0[1], r0[2]}, {r1[0], r1[1], r1[2]}};
        double minus[2][3] = {{r0[0], r0[1], r0[2]}, {r1[0], r1[1], r1[2]}};
        plus[b][k] += 1e-6;
        minus[b][k] -= 1e-6;
        const double* p[2] = {plus[0], plus[1]};
        const double* m[2] = {minus[0], minus[1]};
        double fp, fm;
        ASSERT_TRUE(cost.Evaluate(p, &fp, nullptr));
        ASSERT_TRUE(cost.Evaluate(m, &fm, nullptr));
        EXPECT_NEAR(jac[b][k], (fp - fm) / 2e-6, 1e-7) << "trial " << trial << " block " << b << " " << k;
      }
    }
  }
  // From a camera pitched 0.3 rad down: panning by 0.1 rad about the world's vertical changes
  // the heading's sine by sin(0.1) whatever the pitch; tilting it further (about its own x
  // axis) and rolling it (about its viewing axis) leave the heading as it was.
  const Quat pitched = QuatExp(Vec3(0.3, 0.0, 0.0));
  const Vec3 p0 = QuatLog(pitched);
  for (const auto& [rotated, expected] :
       {std::pair<Quat, double>{pitched * QuatExp(Vec3(0.0, 0.1, 0.0)), std::sin(0.1)},
        {QuatExp(Vec3(0.1, 0.0, 0.0)) * pitched, 0.0},
        {QuatExp(Vec3(0.0, 0.0, 0.1)) * pitched, 0.0}}) {
    const Vec3 v = QuatLog(rotated);
    const double r0[3] = {p0.x, p0.y, p0.z}, r1[3] = {v.x, v.y, v.z};
    const double* p[2] = {r0, r1};
    double res;
    ASSERT_TRUE(cost.Evaluate(p, &res, nullptr));
    EXPECT_NEAR(std::abs(res), 2.0 * std::abs(expected), 1e-12);
  }
  // A camera looking straight down has no heading: no residual, no gradient.
  const double down[3] = {M_PI / 2, 0.0, 0.0}, level[3] = {0.0, 0.0, 0.0};
  const double* p[2] = {down, level};
  double res, j0[3], j1[3];
  double* jac[2] = {j0, j1};
  ASSERT_TRUE(cost.Evaluate(p, &res, jac));
  EXPECT_NEAR(res, 0.0, 1e-9);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(j0[k], 0.0, 1e-6);
}

TEST(ClipCosts, AnchorHeightGradient) {
  AnchorHeightCost cost(0.05, 3.0);
  const double a[3] = {0.4, 0.09, -1.0};
  ExpectGradientsMatch(cost, {a}, "anchor height");
  double r;
  const double* p[1] = {a};
  ASSERT_TRUE(cost.Evaluate(p, &r, nullptr));
  EXPECT_NEAR(r, 3.0 * 0.04, 1e-15);
}

TEST(ClipCosts, SpreadPriorGradientAndValue) {
  // |r|^2 = omega theta^T (I + e e^T)^-1 theta, for 3, 2 and 1 DOF, and no spread (e = 0).
  const double e[3] = {0.8, -1.5, 0.3}, t[3] = {0.2, 0.1, -0.4};
  for (int n : {3, 2, 1}) {
    SpreadPriorCost cost(n, 2.5, e);
    ExpectGradientsMatch(cost, {t}, "spread prior");
    double r[3];
    const double* params[1] = {t};
    ASSERT_TRUE(cost.Evaluate(params, r, nullptr));
    Eigen::MatrixXd cov = Eigen::MatrixXd::Identity(n, n);
    Eigen::VectorXd ev(n), tv(n);
    for (int k = 0; k < n; ++k) ev(k) = e[k], tv(k) = t[k];
    cov += ev * ev.transpose();
    double rr = 0.0;
    for (int k = 0; k < n; ++k) rr += r[k] * r[k];
    const double expected = 2.5 * tv.dot(cov.ldlt().solve(tv));
    EXPECT_NEAR(rr, expected, 1e-14) << n;
    double pt[3], ee;
    EXPECT_NEAR(SpreadPriorCost::Precision(e, n, t, pt, &ee), expected / 2.5, 1e-15) << n;
    const Eigen::VectorXd want = cov.ldlt().solve(tv);
    for (int k = 0; k < n; ++k) EXPECT_NEAR(pt[k], want(k), 1e-15) << n;
  }
  const double zero[3] = {0.0, 0.0, 0.0};
  SpreadPriorCost plain(3, 2.5, zero);
  double r[3];
  const double* params[1] = {t};
  ASSERT_TRUE(plain.Evaluate(params, r, nullptr));
  for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(r[k], std::sqrt(2.5) * t[k]);
}

TEST(ClipCosts, SecondDifferenceGradient) {
  SecondDifferenceCost cost(3, 7.5);
  const double a[3] = {0.1, -2.0, 3.0}, b[3] = {0.4, 0.5, -0.6}, c[3] = {1.0, 2.0, 3.5};
  ExpectGradientsMatch(cost, {a, b, c}, "second difference");
  double r[3];
  const double* p[3] = {a, b, c};
  ASSERT_TRUE(cost.Evaluate(p, r, nullptr));
  EXPECT_DOUBLE_EQ(r[0], 7.5 * (1.0 - 0.8 + 0.1));
}

TEST(ClipCosts, RotationSecondDifferenceGradient) {
  RotationSecondDifferenceCost cost(3.0);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    // Rotation vectors anywhere up to |r| ~ 3 (near pi), neighbours up to 1 rad apart.
    const Vec3 base = (trial % 4 == 3 ? 3.0 : 1.5) * glm::normalize(Vec3(u(rng), u(rng), u(rng)));
    double r[3][3];
    for (int k = 0; k < 3; ++k) {
      const Vec3 v = base + 0.3 * Vec3(u(rng), u(rng), u(rng));
      r[k][0] = v.x, r[k][1] = v.y, r[k][2] = v.z;
    }
    ExpectGradientsMatch(cost, {r[0], r[1], r[2]}, "rotation trial " + std::to_string(trial), 1e-5);
  }
}

TEST(ClipCosts, RotationSecondDifferenceIsZeroForAConstantTurn) {
  // A camera turning at a constant rate has no angular acceleration, whatever the
  // rotation vectors' form (one written the long way round).
  const Quat step = QuatExp(Vec3(0.0, 0.2, 0.05));
  const Quat q0 = QuatExp(Vec3(0.3, -1.0, 2.0));
  const Quat q1 = step * q0, q2 = step * q1;
  Vec3 v1 = QuatLog(q1);
  v1 -= 2.0 * 3.14159265358979323846 * glm::normalize(v1);  // same rotation, other form
  const Vec3 v0 = QuatLog(q0), v2 = QuatLog(q2);
  const double a[3] = {v0.x, v0.y, v0.z}, b[3] = {v1.x, v1.y, v1.z}, c[3] = {v2.x, v2.y, v2.z};
  const double* p[3] = {a, b, c};
  double res[3];
  RotationSecondDifferenceCost cost(1.0);
  ASSERT_TRUE(cost.Evaluate(p, res, nullptr));
  for (double v : res) EXPECT_NEAR(v, 0.0, 1e-12);
}

class ClipSolverTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    clip_ = new Motion(ReadBvh(testing::DataPath("cmu_10_04_walk.bvh")));
    solver_ = std::make_shared<const Skeleton>(WithoutRootTranslation(clip_->skeleton()));
  }
  static void TearDownTestSuite() { delete clip_; }
  static std::vector<int> Points() {
    std::vector<int> p;
    for (const char* n : {"Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightFoot", "Head", "LeftHand",
                          "RightForeArm", "LeftToeBase_End", "RightToeBase"}) {
      p.push_back(solver_->PointIndex(n));
    }
    return p;
  }
  static std::vector<Quat> Pose(int frame) {
    return std::vector<Quat>(clip_->frame_rotations(frame),
                             clip_->frame_rotations(frame) + clip_->num_joints());
  }
  static Motion* clip_;
  static SkeletonPtr solver_;
};
Motion* ClipSolverTest::clip_ = nullptr;
SkeletonPtr ClipSolverTest::solver_;

TEST_F(ClipSolverTest, JointBlockCostGradients) {
  FrameKinematics kin(solver_, Pose(200), Points());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  std::vector<double> theta(kin.num_dofs());
  for (double& t : theta) t = u(rng);
  const double rot[3] = {0.2, 1.9, -0.1}, gamma[1] = {3.5}, root_image[2] = {0.05, -0.1};
  const double root[3] = {0.3, 0.9, -1.2}, anchor[3] = {0.4, 0.05, -1.0};
  for (double focal : {kWeakPerspective, 2.0}) {
    for (int i = 0; i < kin.num_points(); ++i) {
      JointBlocks jb = JointBlocks::Above(*solver_, Points()[i], theta.data());
      std::vector<const double*> params;
      for (int o : jb.offsets) params.push_back(theta.data() + o);
      const std::string label = solver_->point_name(Points()[i]);
      // A point moves only with the joints above it; the root's rotation is one of them
      // for every point but the root itself.
      EXPECT_EQ(jb.offsets.empty(), Points()[i] == solver_->PointIndex("Hips")) << label;
      JointBlockFeatureCost feature(&kin, jb, i, Vec2(0.1, 0.2), focal);
      auto fp = params;
      fp.insert(fp.end(), {rot, gamma, root_image});
      ExpectGradientsMatch(feature, fp, "feature " + label);
      // The focal length an unknown (1/f), at this focal length.
      const double inverse_focal[1] = {FocalToInverse(focal)};
      JointBlockFeatureCost free(&kin, jb, i, Vec2(0.1, 0.2), 7.0, true);
      fp.push_back(inverse_focal);
      ExpectGradientsMatch(free, fp, "feature, free focal " + label);
      ContactCost contact(&kin, jb, i, 2.0);
      auto cp = params;
      cp.insert(cp.end(), {root, anchor});
      ExpectGradientsMatch(contact, cp, "contact " + label);
      // The proportions' log scales one more block of both (the costs bring the kinematics to them).
      std::vector<int> groups(solver_->num_points(), -1);
      for (const auto& [name, g] : std::vector<std::pair<const char*, int>>{{"LeftLeg", 0},
                                                                            {"LeftFoot", 1},
                                                                            {"RightFoot", 1},
                                                                            {"Spine", 2},
                                                                            {"LeftHand", 0},
                                                                            {"Head_End", 2}}) {
        groups[solver_->PointIndex(name)] = g;
      }
      OffsetGroups proportions(solver_, groups);
      const double log_scales[3] = {0.05, -0.08, 0.03};
      JointBlockFeatureCost scaled(&kin, jb, i, Vec2(0.1, 0.2), 7.0, true, &proportions);
      fp.push_back(log_scales);
      ExpectGradientsMatch(scaled, fp, "feature, proportions " + label);
      ContactCost scaled_contact(&kin, jb, i, 2.0, &proportions);
      cp.push_back(log_scales);
      ExpectGradientsMatch(scaled_contact, cp, "contact, proportions " + label);
      const double none[3] = {0.0, 0.0, 0.0};
      proportions.Apply(none, &kin);  // (the next point's costs start at the skeleton)
    }
  }
}

TEST_F(ClipSolverTest, JointBlockFeatureCostMatchesThePerFrameCost) {
  // The same projection as eq. 5's FeatureCost with the root image an unknown.
  FrameKinematics kin(solver_, Pose(300), Points());
  std::vector<double> theta(kin.num_dofs(), 0.05);
  const double rot[3] = {0.1, -2.0, 0.3}, gamma[1] = {4.0}, root_image[2] = {0.1, 0.0};
  for (int i = 0; i < kin.num_points(); ++i) {
    JointBlocks jb = JointBlocks::Above(*solver_, Points()[i], theta.data());
    std::vector<const double*> params;
    for (int o : jb.offsets) params.push_back(theta.data() + o);
    params.insert(params.end(), {rot, gamma, root_image});
    JointBlockFeatureCost a(&kin, jb, i, Vec2(0.3, -0.2), 2.5);
    FeatureCost b(&kin, i, Vec2(0.3, -0.2), 2.5, true, Vec2(0.0));
    const double* pb[4] = {theta.data(), rot, gamma, root_image};
    double ra[2], rb[2];
    ASSERT_TRUE(a.Evaluate(params.data(), ra, nullptr));
    ASSERT_TRUE(b.Evaluate(pb, rb, nullptr));
    EXPECT_NEAR(ra[0], rb[0], 1e-14);
    EXPECT_NEAR(ra[1], rb[1], 1e-14);
  }
}

// A small clip: the walk's frames seen by a camera that turns slowly, one frame's
// start camera thrown far off; contacts of the right toe.
ClipProblem WalkProblem(const Motion& clip, const SkeletonPtr& solver, const std::vector<int>& points,
                        int frames, double focal = kWeakPerspective) {
  ClipProblem p;
  p.skeleton = std::make_shared<const Skeleton>(clip.skeleton());
  p.points = points;
  p.num_frames = frames;
  p.frame_time = 1.0 / 30.0;
  p.focal_length = focal;
  const int nd = SolverDofCount(*p.skeleton);
  FkWorkspace ws(*solver);
  for (int f = 0; f < frames; ++f) {
    const int src = 100 + 4 * f;
    const Quat* q = clip.frame_rotations(src);
    p.reference.insert(p.reference.end(), q, q + clip.num_joints());
    Camera cam;
    cam.rotation = Vec3(0.0, 0.3 + 0.01 * f, 0.0);
    cam.gamma = 4.0;
    ForwardKinematics(*solver, Vec3(0.0), q, &ws);
    for (int pt : points) {
      Vec2 u;
      Project(cam, focal, ws.positions[pt], &u);
      p.features.push_back(u.x);
      p.features.push_back(u.y);
      p.weights.push_back(1.0);
    }
    cam.rotation += Vec3(0.02, -0.03, 0.01);
    p.cameras.push_back(cam);
    const Vec3 root = clip.root_position(src);
    p.root_positions.insert(p.root_positions.end(), {root.x, root.y, root.z});
  }
  p.theta.assign(static_cast<size_t>(frames) * nd, 0.0);
  return p;
}

TEST_F(ClipSolverTest, SolvesAClipAndHoldsItsContacts) {
  ClipProblem p = WalkProblem(*clip_, solver_, Points(), 12);
  ClipContact c;
  c.point = solver_->PointIndex("RightToeBase");
  c.first_frame = 2;
  c.last_frame = 7;
  c.height = 0.04;
  p.contacts.push_back(c);
  ClipSolverOptions o;
  ClipResult r = SolveClip(o, p);
  EXPECT_LT(r.final_cost, 0.1 * r.initial_cost);
  ASSERT_EQ(r.anchors.size(), 3u);
  EXPECT_NEAR(r.anchors[1], 0.04, 3 * o.contact_height_sigma);
  // The contact point stays within a few contact sigmas of its anchor.
  FkWorkspace ws(*solver_);
  const int nd = SolverDofCount(*p.skeleton);
  for (int f = c.first_frame; f <= c.last_frame; ++f) {
    std::vector<Quat> pose(p.reference.begin() + f * clip_->num_joints(),
                           p.reference.begin() + (f + 1) * clip_->num_joints());
    PoseWithDofs(*solver_, Vec3(0.0), pose.data(), r.theta.data() + f * nd, &ws);
    const Vec3 pt = ws.positions[c.point] +
                    Vec3(r.root_positions[3 * f], r.root_positions[3 * f + 1], r.root_positions[3 * f + 2]);
    EXPECT_LT(glm::length(pt - Vec3(r.anchors[0], r.anchors[1], r.anchors[2])), 5 * o.contact_sigma) << f;
  }
  for (const Camera& cam : r.cameras) EXPECT_LE(glm::length(cam.rotation), 3.14159265358979323846 + 1e-12);
}

// The walk's skeleton with some offsets scaled: `scales` maps point names to factors.
Skeleton WithScaledOffsets(const Skeleton& s, const std::vector<std::pair<const char*, double>>& scales) {
  std::vector<Vec3> joints(s.num_joints()), ends(s.num_end_sites());
  for (int j = 0; j < s.num_joints(); ++j) joints[j] = s.offset(j);
  for (int e = 0; e < s.num_end_sites(); ++e) ends[e] = s.end_site(e).offset;
  for (const auto& [name, factor] : scales) {
    const int p = s.PointIndex(name);
    (p < s.num_joints() ? joints[p] : ends[p - s.num_joints()]) *= factor;
  }
  return s.WithOffsets(joints, ends);
}

TEST_F(ClipSolverTest, ProportionGradientMatchesFiniteDifferences) {
  // The structured solve's gradient against central differences of its objective, in the
  // proportions' log scales and in every other kind of unknown, with the proportions moving
  // features, a contact and a free focal length (a robust loss and a robust prior on).
  ClipProblem p = WalkProblem(*clip_, solver_, Points(), 6, 2.0);
  p.contacts.push_back({solver_->PointIndex("RightToeBase"), 1, 4, 0.04});
  p.offset_groups.assign(solver_->num_points(), -1);
  const std::vector<std::pair<const char*, int>> groups = {
      {"LeftLeg", 0},      {"RightLeg", 0}, {"LeftFoot", 1}, {"RightFoot", 1},
      {"RightToeBase", 1}, {"Spine", 2},    {"Head_End", 3}, {"LeftHand", 4}};
  for (const auto& [name, g] : groups) p.offset_groups[solver_->PointIndex(name)] = g;
  p.log_scales = {0.05, -0.03, 0.02, 0.1, -0.05};
  for (size_t i = 0; i < p.features.size(); ++i) p.features[i] += 0.004 * std::sin(1.7 * i);
  for (size_t i = 0; i < p.theta.size(); ++i) p.theta[i] = 0.03 * std::cos(0.9 * i);
  ClipSolverOptions o;
  o.estimate_focal_length = true;
  o.prior_robust_angle = 0.05;
  o.loss_scale = 0.005;
  internal::ClipLmSolver solver(o, p);
  std::vector<double> x = solver.Unknowns(), g, unused;
  solver.CostAndGradient(x, &g);
  const size_t nf = 6, nd = SolverDofCount(*p.skeleton), n_theta = nf * nd, n_y = nf * 9;
  ASSERT_EQ(x.size(), n_theta + n_y + 3 + 5 + 1);  // the anchor, five log scales, 1/f
  std::vector<size_t> probe = {0,
                               nd + 7,
                               3 * nd + 20,
                               n_theta + 3,
                               n_theta + 9 + 1,
                               n_theta + 2 * 9 + 7,
                               n_theta + n_y,
                               n_theta + n_y + 1,
                               n_theta + n_y + 8};
  for (size_t k = 0; k < 5; ++k) probe.push_back(n_theta + n_y + 3 + k);
  for (size_t i : probe) {
    const double h = 1e-6;
    std::vector<double> a = x, b = x;
    a[i] += h, b[i] -= h;
    const double numeric =
        (solver.CostAndGradient(a, &unused) - solver.CostAndGradient(b, &unused)) / (2 * h);
    EXPECT_NEAR(g[i], numeric, 1e-5 * std::max(1.0, std::abs(numeric))) << "unknown " << i;
  }
}

TEST_F(ClipSolverTest, EstimatesTheActorsProportions) {
  // Features of an actor with shins 10% shorter and a left forearm 10% longer than the
  // reference skeleton's: with those offsets as two groups the solve finds the shins' scale
  // and moves the forearm's most of the way (one point, the hand, sees it, and a bent elbow
  // explains part of it), and its minimum is far lower than with the reference's proportions
  // held.
  const auto actor = std::make_shared<const Skeleton>(WithoutRootTranslation(
      WithScaledOffsets(clip_->skeleton(), {{"LeftFoot", 0.9}, {"RightFoot", 0.9}, {"LeftHand", 1.1}})));
  ClipProblem held = WalkProblem(*clip_, actor, Points(), 12);
  ClipProblem p = held;
  p.offset_groups.assign(solver_->num_points(), -1);
  p.offset_groups[solver_->PointIndex("LeftFoot")] = p.offset_groups[solver_->PointIndex("RightFoot")] = 0;
  p.offset_groups[solver_->PointIndex("LeftHand")] = 1;
  ClipSolverOptions o;
  o.max_iterations = 30;
  const ClipResult r = SolveClip(o, p), r_held = SolveClip(o, held);
  ASSERT_EQ(r.log_scales.size(), 2u);
  EXPECT_NEAR(r.log_scales[0], std::log(0.9), 0.02);
  EXPECT_GT(r.log_scales[1], 0.6 * std::log(1.1));
  EXPECT_LT(r.log_scales[1], std::log(1.1) + 0.02);
  EXPECT_LT(r.final_cost, 0.2 * r_held.final_cost) << r.final_cost << " " << r_held.final_cost;
}

// `o` run to the minimum (100 iterations, tight tolerances) by both backends, which start at
// the same cost and end at the same minimum; (structured, Ceres).
std::pair<ClipResult, ClipResult> BothBackendsToTheMinimum(const ClipProblem& p, ClipSolverOptions o) {
  o.max_iterations = 100;
  o.function_tolerance = 1e-12;
  o.linear_iterations = 50;
  ClipSolverOptions oc = o;
  oc.backend = ClipBackend::kCeres;
  ClipResult a = SolveClip(o, p), b = SolveClip(oc, p);
  EXPECT_NEAR(a.initial_cost, b.initial_cost, 1e-12 * b.initial_cost);
  EXPECT_NEAR(a.final_cost, b.final_cost, 1e-3 * b.final_cost);
  return {std::move(a), std::move(b)};
}

TEST_F(ClipSolverTest, ProportionsReachTheCeresMinimum) {
  // The proportions in both backends: the same objective, the same minimum and scales, with a
  // contact, a free focal length and a robust loss.
  const auto actor = std::make_shared<const Skeleton>(WithoutRootTranslation(
      WithScaledOffsets(clip_->skeleton(), {{"LeftFoot", 0.92}, {"RightFoot", 0.92}, {"LeftLeg", 1.05}})));
  ClipProblem p = WalkProblem(*clip_, actor, Points(), 12, 2.0);
  p.contacts.push_back({solver_->PointIndex("RightToeBase"), 3, 8, 0.04});
  p.offset_groups.assign(solver_->num_points(), -1);
  p.offset_groups[solver_->PointIndex("LeftFoot")] = p.offset_groups[solver_->PointIndex("RightFoot")] = 0;
  p.offset_groups[solver_->PointIndex("LeftLeg")] = 1;
  p.log_scales = {0.01, -0.01};
  ClipSolverOptions o;
  o.estimate_focal_length = true;
  const auto [a, b] = BothBackendsToTheMinimum(p, o);
  EXPECT_LT(a.final_cost, 0.1 * a.initial_cost);
  ASSERT_EQ(a.log_scales.size(), 2u);
  ASSERT_EQ(b.log_scales.size(), 2u);
  for (int g = 0; g < 2; ++g) EXPECT_NEAR(a.log_scales[g], b.log_scales[g], 2e-3) << g;
  EXPECT_NEAR(a.log_scales[0], std::log(0.92), 0.03);
}

TEST_F(ClipSolverTest, StructuredBackendReachesCeresMinimum) {
  // The same objective minimised by our structured Levenberg-Marquardt and by ceres::Solve:
  // both start at the same cost and end at the same minimum, with a robust loss, a robust
  // prior and a contact.
  ClipProblem p = WalkProblem(*clip_, solver_, Points(), 15);
  p.contacts.push_back({solver_->PointIndex("RightToeBase"), 3, 9, 0.04});
  p.features[2 * 7 * Points().size() + 5] += 0.05;  // an outlier
  ClipSolverOptions o;
  o.prior_robust_angle = 0.1;
  o.camera_tilt_rate_sigma = 0.5;
  o.camera_heading_rate_sigma = 0.5;
  const auto [a, b] = BothBackendsToTheMinimum(p, o);
  EXPECT_LT(a.final_cost, 0.1 * a.initial_cost);
  for (size_t i = 0; i < a.theta.size(); ++i) EXPECT_NEAR(a.theta[i], b.theta[i], 2e-3) << i;
  for (size_t i = 0; i < a.root_positions.size(); ++i)
    EXPECT_NEAR(a.root_positions[i], b.root_positions[i], 1e-3);
}

TEST_F(ClipSolverTest, PriorScalesPerFrameAndJointInBothBackends) {
  // ClipProblem.prior_scales: uneven factors (0 for one joint in one frame) reach the same
  // minimum in both backends, with the robust prior; 2 everywhere is the prior weight doubled.
  ClipProblem p = WalkProblem(*clip_, solver_, Points(), 12);
  p.contacts.push_back({solver_->PointIndex("RightToeBase"), 3, 8, 0.04});
  const int nj = solver_->num_joints();
  p.prior_scales.resize(static_cast<size_t>(p.num_frames) * nj);
  for (size_t i = 0; i < p.prior_scales.size(); ++i)
    p.prior_scales[i] = 0.2 + 0.15 * static_cast<double>(i % 11);
  p.prior_scales[5 * nj + solver_->JointIndex("LeftLeg")] = 0.0;
  // And a spread along some DOF in every frame (ClipProblem.prior_spread).
  p.prior_spread.resize(p.theta.size());
  for (size_t i = 0; i < p.prior_spread.size(); ++i)
    p.prior_spread[i] = 2.0 * std::sin(1.3 * static_cast<double>(i));
  ClipSolverOptions o;
  o.prior_weight = 2e-3;
  o.prior_robust_angle = 0.1;
  const auto [a, b] = BothBackendsToTheMinimum(p, o);
  EXPECT_LT(a.final_cost, 0.1 * a.initial_cost);
  for (size_t i = 0; i < a.theta.size(); ++i) EXPECT_NEAR(a.theta[i], b.theta[i], 2e-3) << i;
  // Gauss-Newton on the right Hessian converges as fast as Ceres (without the spread's
  // off-diagonal terms the structured solve took 14 iterations here instead of 6).
  EXPECT_LE(a.iterations, b.iterations + 3) << a.iterations << " against " << b.iterations;
  // The scales change the minimum: without them the solve ends elsewhere.
  ClipProblem plain = p;
  plain.prior_scales.clear();
  const ClipResult c = SolveClip(o, plain);
  double moved = 0.0;
  for (size_t i = 0; i < a.theta.size(); ++i) moved = std::max(moved, std::abs(a.theta[i] - c.theta[i]));
  EXPECT_GT(moved, 1e-4);
  // Without the spread the minimum moves too.
  ClipProblem unspread = p;
  unspread.prior_spread.clear();
  const ClipResult d = SolveClip(o, unspread);
  moved = 0.0;
  for (size_t i = 0; i < a.theta.size(); ++i) moved = std::max(moved, std::abs(a.theta[i] - d.theta[i]));
  EXPECT_GT(moved, 1e-4);
  // Uniform 2 is prior_weight x 2 (the Huber's angle stays an angle).
  p.prior_spread.clear();
  plain.prior_spread.clear();
  p.prior_scales.assign(p.prior_scales.size(), 2.0);
  ClipSolverOptions doubled = o;
  doubled.prior_weight = 2.0 * o.prior_weight;
  for (ClipBackend backend : {ClipBackend::kStructured, ClipBackend::kCeres}) {
    o.backend = doubled.backend = backend;
    const ClipResult x = SolveClip(o, p), y = SolveClip(doubled, plain);
    EXPECT_NEAR(x.initial_cost, y.initial_cost, 1e-12 * y.initial_cost);
    EXPECT_NEAR(x.final_cost, y.final_cost, 1e-9 * y.final_cost);
  }
}

TEST_F(ClipSolverTest, EstimatesTheFocalLengthAsCeresDoes) {
  // Features seen at f = 2, the solve started at f = 1.2 with the focal length free: both
  // backends end at the same minimum and near the true focal length; held fixed at 1.2, the
  // minimum is higher.
  ClipProblem p = WalkProblem(*clip_, solver_, Points(), 15, 2.0);
  p.contacts.push_back({solver_->PointIndex("RightToeBase"), 3, 9, 0.04});
  p.focal_length = 1.2;
  ClipSolverOptions o;
  o.max_iterations = 100;
  o.function_tolerance = 1e-12;
  o.linear_iterations = 50;
  const ClipResult fixed = SolveClip(o, p);
  EXPECT_EQ(fixed.focal_length, 1.2);
  o.estimate_focal_length = true;
  ClipSolverOptions oc = o;
  oc.backend = ClipBackend::kCeres;
  const ClipResult a = SolveClip(o, p), b = SolveClip(oc, p);
  EXPECT_NEAR(a.initial_cost, b.initial_cost, 1e-12 * b.initial_cost);
  EXPECT_NEAR(a.final_cost, b.final_cost, 1e-3 * b.final_cost);
  EXPECT_LT(a.final_cost, 0.5 * fixed.final_cost);
  EXPECT_NEAR(a.focal_length, b.focal_length, 1e-2 * b.focal_length);
  EXPECT_NEAR(a.focal_length, 2.0, 0.2);
  // The estimate stays in [min_focal_length, infinity], from weak perspective too; held on
  // the bound (the features want f = 2), the solve converges to the minimum it has there:
  // that of the focal length fixed at the bound.
  p.focal_length = kWeakPerspective;
  o.min_focal_length = 2.5;
  const ClipResult c = SolveClip(o, p);
  EXPECT_EQ(c.focal_length, 2.5);
  EXPECT_TRUE(c.converged) << c.report;
  ClipSolverOptions at_bound = o;
  at_bound.estimate_focal_length = false;
  p.focal_length = 2.5;
  EXPECT_NEAR(c.final_cost, SolveClip(at_bound, p).final_cost, 1e-6 * c.final_cost);
  for (double bad : {0.0, 1e-4, 2e6, std::nan("")}) {
    o.min_focal_length = bad;
    EXPECT_NE(o.Validate().find("min_focal_length"), std::string::npos) << bad;
  }
}

TEST_F(ClipSolverTest, ResultDoesNotDependOnTheThreads) {
  // 40 frames: long enough for two threads (one per 16 frames), each frame's terms are
  // computed alone and summed in frame order, so the solves agree to the bit.
  ClipProblem p = WalkProblem(*clip_, solver_, Points(), 40);
  p.contacts.push_back({solver_->PointIndex("RightToeBase"), 3, 9, 0.04});
  ClipSolverOptions one, two;
  one.num_threads = 1;
  two.num_threads = 2;
  const ClipResult a = SolveClip(one, p), b = SolveClip(two, p);
  EXPECT_LT(a.final_cost, a.initial_cost);
  EXPECT_EQ(a.final_cost, b.final_cost);
  EXPECT_EQ(a.theta, b.theta);
  EXPECT_EQ(a.root_positions, b.root_positions);
  one.estimate_focal_length = two.estimate_focal_length = true;
  p.focal_length = 1.5;
  const ClipResult c = SolveClip(one, p), d = SolveClip(two, p);
  EXPECT_NE(c.focal_length, 1.5);
  EXPECT_EQ(c.focal_length, d.focal_length);
  EXPECT_EQ(c.theta, d.theta);
  one.num_threads = -1;
  EXPECT_NE(one.Validate().find("num_threads"), std::string::npos);
}

TEST_F(ClipSolverTest, CamerasStartingAboutOneAxisOrAtZero) {
  // Blocks of the reduced system that are zero at the start fill in later: the structured
  // backend once factorised them into a pattern analysed without them (heap corruption).
  for (const Vec3& start : {Vec3(0.0), Vec3(0.0, 0.5, 0.0)}) {
    ClipProblem p = WalkProblem(*clip_, solver_, Points(), 12);
    for (Camera& c : p.cameras) c.rotation = start;
    p.contacts.push_back({solver_->PointIndex("RightToeBase"), 2, 7, 0.04});
    ClipSolverOptions o;
    o.max_iterations = 30;
    ClipSolverOptions oc = o;
    oc.backend = ClipBackend::kCeres;
    const ClipResult a = SolveClip(o, p), b = SolveClip(oc, p);
    EXPECT_LT(a.final_cost, 0.1 * a.initial_cost);
    EXPECT_NEAR(a.final_cost, b.final_cost, 1e-2 * b.final_cost);
  }
}

TEST_F(ClipSolverTest, OneFrameContactsLeaveTheRootPathWhereItStarts) {
  // A contact of one frame cannot fix the root path's slope: the path is held, as without
  // contacts, instead of ending wherever the start happened to tilt it.
  ClipProblem p = WalkProblem(*clip_, solver_, Points(), 10);
  p.contacts.push_back({solver_->PointIndex("RightToeBase"), 2, 2, 0.04});
  p.contacts.push_back({solver_->PointIndex("LeftToeBase"), 7, 7, 0.04});
  for (ClipBackend backend : {ClipBackend::kStructured, ClipBackend::kCeres}) {
    ClipSolverOptions o;
    o.backend = backend;
    const ClipResult r = SolveClip(o, p);
    for (size_t i = 0; i < r.root_positions.size(); ++i) EXPECT_EQ(r.root_positions[i], p.root_positions[i]);
  }
}

TEST_F(ClipSolverTest, InvalidProportionsAreNamed) {
  ClipProblem p = WalkProblem(*clip_, solver_, Points(), 4);
  ClipSolverOptions o;
  auto expect_message = [&](const ClipProblem& q, const ClipSolverOptions& oo, const std::string& part) {
    try {
      SolveClip(oo, q);
      ADD_FAILURE() << "no error for " << part;
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  ClipProblem q = p;
  q.offset_groups = {0, 1};
  expect_message(q, o, "ClipProblem.offset_groups: expected one group per skeleton point");
  q.offset_groups.assign(solver_->num_points(), -1);
  q.offset_groups[3] = kMaxOffsetGroups;
  expect_message(q, o, "ClipProblem.offset_groups[3]");
  q.offset_groups[3] = 0;
  q.log_scales = {0.1, 0.2};
  expect_message(q, o, "ClipProblem.log_scales: expected one per offset group (1)");
  q.log_scales = {std::nan("")};
  expect_message(q, o, "ClipProblem.log_scales[0]");
  ClipProblem r = p;
  r.log_scales = {0.1};
  expect_message(r, o, "given without offset_groups");
  q.offset_groups.assign(solver_->num_points(), -1);
  q.log_scales.clear();
  expect_message(q, o, "no offset is in a group");
  ClipProblem ps = p;
  ps.prior_scales = {1.0, 2.0};
  expect_message(ps, o, "ClipProblem.prior_scales: expected frames x joints = 4 x ");
  ps.prior_scales.assign(static_cast<size_t>(4 * solver_->num_joints()), 1.0);
  ps.prior_scales[solver_->num_joints() + 2] = -1.0;
  expect_message(ps, o, "ClipProblem.prior_scales[frame 1, joint 2]");
  ps.prior_scales[solver_->num_joints() + 2] = std::nan("");
  expect_message(ps, o, "ClipProblem.prior_scales[frame 1, joint 2]");
  ClipProblem sp = p;
  sp.prior_spread = {0.5};
  expect_message(sp, o, "ClipProblem.prior_spread: expected frames x solver DOF = 4 x ");
  sp.prior_spread.assign(p.theta.size(), 0.0);
  sp.prior_spread[p.theta.size() / 4 + 1] = std::nan("");
  expect_message(sp, o, "ClipProblem.prior_spread[frame 1, DOF 1]");
  ClipSolverOptions bad = o;
  bad.proportion_sigma = 0.0;
  expect_message(p, bad, "ClipSolverOptions.proportion_sigma");
  bad.proportion_sigma = 0.5;
  expect_message(p, bad, "ClipSolverOptions.proportion_sigma");
}

TEST_F(ClipSolverTest, InvalidInputIsNamedBeforeCeresSeesIt) {
  ClipProblem p = WalkProblem(*clip_, solver_, Points(), 5);
  ClipSolverOptions o;
  o.contact_sigma = 0.0;
  try {
    SolveClip(o, p);
    FAIL() << "no error";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("ClipSolverOptions.contact_sigma"), std::string::npos) << e.what();
  }
  o = ClipSolverOptions();
  o.camera_tilt_rate_sigma = 0.0;
  EXPECT_NE(o.Validate().find("camera_tilt_rate_sigma"), std::string::npos);
  o = ClipSolverOptions();
  o.camera_heading_rate_sigma = -1.0;
  EXPECT_NE(o.Validate().find("camera_heading_rate_sigma"), std::string::npos);
  ClipProblem bad = p;
  bad.contacts.push_back({solver_->PointIndex("LeftFoot"), 3, 9, 0.0});
  try {
    SolveClip(ClipSolverOptions(), bad);
    FAIL() << "no error";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("ClipProblem.contacts[0]"), std::string::npos) << e.what();
  }
  bad = p;
  bad.cameras[2].gamma = -1.0;
  EXPECT_THROW(SolveClip(ClipSolverOptions(), bad), InvalidArgument);
  bad = p;
  bad.frame_time = 0.0;
  EXPECT_THROW(SolveClip(ClipSolverOptions(), bad), InvalidArgument);
}

}  // namespace
}  // namespace motionrecon
