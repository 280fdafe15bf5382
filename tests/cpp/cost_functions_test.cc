#include "cost_functions.h"

#include <gtest/gtest.h>

#include "gradient_check.h"
#include "motionrecon/bvh.h"
#include "motionrecon/status.h"
#include "test_util.h"

namespace motionrecon {
namespace {

class CostTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    clip_ = new Motion(ReadBvh(testing::DataPath("cmu_10_02_soccer_kick.bvh")));
    solver_ = std::make_shared<const Skeleton>(WithoutRootTranslation(clip_->skeleton()));
  }
  static void TearDownTestSuite() { delete clip_; }
  static std::vector<int> Points() {
    std::vector<int> p;
    for (const char* n : {"Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightFoot", "Head", "LeftHand",
                          "RightForeArm", "LeftToeBase_End"}) {
      p.push_back(solver_->PointIndex(n));
    }
    return p;
  }
  static Motion* clip_;
  static SkeletonPtr solver_;
};
Motion* CostTest::clip_ = nullptr;
SkeletonPtr CostTest::solver_;

using testing::ExpectGradientsMatch;

TEST_F(CostTest, FeatureCostGradientWithRootFeature) {
  const int frame = 120;
  std::vector<Quat> base(clip_->frame_rotations(frame), clip_->frame_rotations(frame) + clip_->num_joints());
  FrameKinematics kin(solver_, base, Points());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  std::vector<double> theta(kin.num_dofs());
  for (double& t : theta) t = u(rng);
  double rotation[3] = {0.2, 1.3, -0.1}, gamma[1] = {2.5};
  for (double focal : {kWeakPerspective, 3.0}) {
    for (int i = 0; i < kin.num_points(); ++i) {
      FeatureCost cost(&kin, i, Vec2(0.1, -0.3), focal, false, Vec2(0.05, 0.02));
      ExpectGradientsMatch(cost, {theta.data(), rotation, gamma}, "point " + std::to_string(i));
    }
  }
}

TEST_F(CostTest, FeatureCostGradientWithUnknownRootImage) {
  const int frame = 300;
  std::vector<Quat> base(clip_->frame_rotations(frame), clip_->frame_rotations(frame) + clip_->num_joints());
  FrameKinematics kin(solver_, base, Points());
  std::vector<double> theta(kin.num_dofs(), 0.0);  // at the reference pose
  double rotation[3] = {0.0, 0.0, 0.0}, gamma[1] = {3.0}, root[2] = {0.1, 0.2};
  for (int i = 0; i < kin.num_points(); ++i) {
    FeatureCost cost(&kin, i, Vec2(0.3, 0.3), 2.0, true, Vec2(0.0));
    ExpectGradientsMatch(cost, {theta.data(), rotation, gamma, root}, "root unknown " + std::to_string(i));
  }
}

TEST_F(CostTest, FeatureResidualIsObservedMinusProjection) {
  const int frame = 50;
  std::vector<Quat> base(clip_->frame_rotations(frame), clip_->frame_rotations(frame) + clip_->num_joints());
  FrameKinematics kin(solver_, base, Points());
  std::vector<double> theta(kin.num_dofs(), 0.0);
  double rotation[3] = {0.1, 0.2, 0.3}, gamma[1] = {2.0};
  FeatureCost cost(&kin, 3, Vec2(0.4, -0.1), 2.5, false, Vec2(0.05, 0.0));
  const double* params[3] = {theta.data(), rotation, gamma};
  double r[2];
  ASSERT_TRUE(cost.Evaluate(params, r, nullptr));
  Camera cam;
  cam.rotation = Vec3(0.1, 0.2, 0.3);
  cam.gamma = 2.0;
  cam.root_image = Vec2(0.05, 0.0);
  FkWorkspace ws(*solver_);
  ForwardKinematics(*solver_, Vec3(0.0), base.data(), &ws);
  Vec2 u;
  ASSERT_TRUE(Project(cam, 2.5, ws.positions[Points()[3]], &u));
  EXPECT_NEAR(r[0], 0.4 - u.x, 1e-15);
  EXPECT_NEAR(r[1], -0.1 - u.y, 1e-15);
  // Behind the camera: the evaluation fails instead of returning garbage.
  double near_gamma[1] = {1e-3};
  const double* behind[3] = {theta.data(), rotation, near_gamma};
  FeatureCost persp(&kin, 3, Vec2(0.0), 0.01, false, Vec2(0.0));
  bool any_failed = false;
  for (int i = 0; i < kin.num_points(); ++i) {
    FeatureCost c(&kin, i, Vec2(0.0), 0.01, false, Vec2(0.0));
    any_failed |= !c.Evaluate(behind, r, nullptr);
  }
  EXPECT_TRUE(any_failed);
}

TEST_F(CostTest, PriorCostGradientAndValue) {
  PriorCost prior(solver_->dof_map().num_dofs(), 0.04);
  std::vector<double> theta(solver_->dof_map().num_dofs());
  for (size_t k = 0; k < theta.size(); ++k) theta[k] = 0.01 * static_cast<double>(k) - 0.1;
  ExpectGradientsMatch(prior, {theta.data()}, "prior");
  std::vector<double> r(theta.size());
  const double* params[1] = {theta.data()};
  ASSERT_TRUE(prior.Evaluate(params, r.data(), nullptr));
  EXPECT_NEAR(r[5], 0.2 * theta[5], 1e-15);
  EXPECT_THROW(PriorCost(3, -1.0), InvalidArgument);
}

TEST_F(CostTest, SolverSkeletonHasNoRootTranslation) {
  EXPECT_EQ(solver_->dof_map().num_dofs(), 37);
  EXPECT_FALSE(solver_->dof_map().root_translation());
  EXPECT_THROW(FrameKinematics(clip_->skeleton_ptr(), std::vector<Quat>(31), {0}), InvalidArgument);
}

TEST(FrameKinematics, MovesToScaledOffsetsOnly) {
  // Moved to a skeleton with longer segments (its workspace rebound, not rebuilt), a frame's
  // kinematics give that skeleton's positions and Jacobian, exactly as new kinematics would; a
  // skeleton whose zero offsets or parents differ is refused.
  const Motion m = ReadBvh(testing::DataPath("cmu_10_01_soccer_kick.bvh"));
  const Skeleton s = WithoutRootTranslation(m.skeleton());
  std::vector<Vec3> joints(s.num_joints()), ends(s.num_end_sites());
  for (int j = 0; j < s.num_joints(); ++j) joints[j] = s.offset(j) * (1.0 + 0.01 * j);
  for (int e = 0; e < s.num_end_sites(); ++e) ends[e] = s.end_site(e).offset * 1.1;
  const auto base = std::make_shared<const Skeleton>(s);
  const auto longer = std::make_shared<const Skeleton>(s.WithOffsets(joints, ends));
  const std::vector<Quat> pose(m.frame_rotations(9), m.frame_rotations(9) + s.num_joints());
  std::vector<int> points;
  for (int p = 0; p < s.num_points(); ++p) points.push_back(p);
  FrameKinematics moved(base, pose, points), fresh(longer, pose, points);
  std::vector<double> theta(s.dof_map().num_dofs(), 0.05);
  moved.Update(theta.data());  // (at the base skeleton first)
  moved.SetSkeleton(longer);
  moved.Update(theta.data());
  fresh.Update(theta.data());
  for (int p = 0; p < s.num_points(); ++p) {
    EXPECT_EQ(moved.position(p), fresh.position(p)) << p;
    for (int k = 0; k < 3 * s.dof_map().num_dofs(); ++k)
      EXPECT_EQ(moved.jacobian(p)[k], fresh.jacobian(p)[k]);
  }
  joints[s.JointIndex("LHipJoint")] = Vec3(0.1, 0.0, 0.0);  // a zero offset made nonzero
  EXPECT_THROW(moved.SetSkeleton(std::make_shared<const Skeleton>(s.WithOffsets(joints, ends))),
               InvalidArgument);
}

}  // namespace
}  // namespace motionrecon
