#include "motionrecon/forward_kinematics.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "motionrecon/bvh.h"
#include "motionrecon/status.h"
#include "test_util.h"

namespace motionrecon {
namespace {

// Central differences of the point positions with respect to theta.
std::vector<double> NumericJacobian(const Skeleton& s, const Vec3& root, const Quat* base,
                                    std::vector<double> theta, const std::vector<int>& points) {
  const int nd = s.dof_map().num_dofs();
  const int n = static_cast<int>(points.size());
  std::vector<double> jac(3 * n * nd);
  FkWorkspace ws(s);
  const double h = 1e-6;
  for (int k = 0; k < nd; ++k) {
    const double keep = theta[k];
    std::vector<Vec3> plus(n), minus(n);
    theta[k] = keep + h;
    PoseWithDofs(s, root, base, theta.data(), &ws);
    for (int i = 0; i < n; ++i) plus[i] = ws.positions[points[i]];
    theta[k] = keep - h;
    PoseWithDofs(s, root, base, theta.data(), &ws);
    for (int i = 0; i < n; ++i) minus[i] = ws.positions[points[i]];
    theta[k] = keep;
    for (int i = 0; i < n; ++i) {
      const Vec3 d = (plus[i] - minus[i]) / (2.0 * h);
      for (int c = 0; c < 3; ++c) jac[(3 * i + c) * nd + k] = d[c];
    }
  }
  return jac;
}

void ExpectJacobianMatches(const Skeleton& s, const Vec3& root, const Quat* base,
                           const std::vector<double>& theta, const std::string& label) {
  std::vector<int> points(s.num_points());
  for (int p = 0; p < s.num_points(); ++p) points[p] = p;
  const int nd = s.dof_map().num_dofs();
  std::vector<double> jac(3 * points.size() * nd), pos(3 * points.size());
  FkWorkspace ws(s);
  PointJacobian(s, root, base, theta.data(), points.data(), static_cast<int>(points.size()), &ws, pos.data(),
                jac.data());
  const auto num = NumericJacobian(s, root, base, theta, points);
  double worst = 0.0;
  for (size_t i = 0; i < jac.size(); ++i) worst = std::max(worst, std::abs(jac[i] - num[i]));
  // Positions are ~1 m; central differences with h = 1e-6 are good to ~1e-9.
  EXPECT_LT(worst, 1e-8) << label;
}

class FkTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    clip_ = new Motion(ReadBvh(testing::DataPath("cmu_10_01_soccer_kick.bvh")));
  }
  static void TearDownTestSuite() { delete clip_; }
  static Motion* clip_;
};
Motion* FkTest::clip_ = nullptr;

TEST_F(FkTest, JacobianAtBasePoseOfManyRealFrames) {
  const Skeleton& s = clip_->skeleton();
  const std::vector<double> zero(s.dof_map().num_dofs(), 0.0);
  for (int f = 1; f < clip_->num_frames(); f += 97) {
    ExpectJacobianMatches(s, clip_->root_position(f), clip_->frame_rotations(f), zero,
                          "frame " + std::to_string(f));
  }
}

TEST_F(FkTest, JacobianAtRandomIncrements) {
  const Skeleton& s = clip_->skeleton();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<double> theta(s.dof_map().num_dofs());
    for (double& t : theta) t = u(rng);  // up to ~1.7 rad per ball joint
    const int f = 1 + trial * 37;
    ExpectJacobianMatches(s, clip_->root_position(f), clip_->frame_rotations(f), theta,
                          "trial " + std::to_string(trial));
  }
}

TEST_F(FkTest, JacobianAtRandomRotationsOfAllJoints) {
  const Skeleton& s = clip_->skeleton();
  std::mt19937 rng(8);
  std::vector<Quat> base(s.num_joints());
  for (auto& q : base) q = testing::RandomQuat(rng);
  std::vector<double> theta(s.dof_map().num_dofs());
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (double& t : theta) t = u(rng);
  ExpectJacobianMatches(s, Vec3(0.3, 1.0, -2.0), base.data(), theta, "random");
}

TEST_F(FkTest, JacobianAtStraightHinges) {
  // Frame 0 is the T-pose: knees and elbows straight (zero rotation).
  const Skeleton& s = clip_->skeleton();
  for (const char* hinge : {"LeftLeg", "RightLeg", "LeftForeArm", "RightForeArm"}) {
    EXPECT_LT(AngleBetween(clip_->rotation(0, s.JointIndex(hinge)), IdentityQuat()), 1e-12) << hinge;
  }
  std::vector<double> zero(s.dof_map().num_dofs(), 0.0);
  ExpectJacobianMatches(s, clip_->root_position(0), clip_->frame_rotations(0), zero, "T-pose");
  // And all-identity rotations (the rest pose).
  std::vector<Quat> rest(s.num_joints(), IdentityQuat());
  ExpectJacobianMatches(s, Vec3(0.0), rest.data(), zero, "rest");
}

TEST(Fk, JacobianOfGenericSkeletonWithPartialAxes) {
  const Motion m = ReadBvh(testing::FixturePath("two_joints.bvh"));
  const Skeleton s =
      m.skeleton().WithDofMap(DofMap(false, {{Vec3(0, 1, 0), Vec3(1, 0, 1)}, {Vec3(1, 1, 0)}}));
  ExpectJacobianMatches(s, m.root_position(1), m.frame_rotations(1), {0.4, -0.7, 1.1}, "partial");
}

// Ball joints with the axes x, y, z take a shorter path (increment = their
// DOF values, axes = columns of R Jr); the same axes listed as y, z, x take
// the general one. Both must give the same pose and axes, with and without
// theta.
TEST_F(FkTest, BallJointsWithXyzAxesMatchTheGeneralPath) {
  const Skeleton& s = clip_->skeleton();
  const DofMap& map = s.dof_map();
  std::vector<std::vector<Vec3>> rotated;
  for (int j = 0; j < s.num_joints(); ++j) {
    std::vector<Vec3> axes = map.axes(j);
    if (axes.size() == 3) {
      ASSERT_EQ(axes[0], Vec3(1, 0, 0));
      std::rotate(axes.begin(), axes.begin() + 1, axes.end());
    }
    rotated.push_back(axes);
  }
  const Skeleton r = s.WithDofMap(DofMap(map.root_translation(), rotated));
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  std::vector<double> theta(map.num_dofs()), theta_r(map.num_dofs());
  for (double& t : theta) t = u(rng);
  // DOF i of a ball joint in `r` is DOF (i + 1) % 3 in `s`.
  std::vector<int> same(map.num_dofs());
  for (int k = 0; k < map.num_dofs(); ++k) same[k] = k;
  for (int j = 0; j < s.num_joints(); ++j) {
    if (map.joint_dofs(j) != 3) continue;
    const int o = map.joint_offset(j);
    for (int i = 0; i < 3; ++i) same[o + i] = o + (i + 1) % 3;
  }
  for (int k = 0; k < map.num_dofs(); ++k) theta_r[k] = theta[same[k]];
  FkWorkspace a(s), b(r);
  const int f = 300;
  for (const bool with_theta : {true, false}) {
    PoseWithDofs(s, clip_->root_position(f), clip_->frame_rotations(f), with_theta ? theta.data() : nullptr,
                 &a);
    DofAxes(s, with_theta ? theta.data() : nullptr, &a);
    PoseWithDofs(r, clip_->root_position(f), clip_->frame_rotations(f), with_theta ? theta_r.data() : nullptr,
                 &b);
    DofAxes(r, with_theta ? theta_r.data() : nullptr, &b);
    for (int p = 0; p < s.num_points(); ++p)
      EXPECT_LT(glm::length(a.positions[p] - b.positions[p]), 1e-15) << p;
    for (int k = 0; k < map.num_dofs(); ++k) {
      EXPECT_LT(glm::length(a.dof_axes[same[k]] - b.dof_axes[k]), 1e-15)
          << "DOF " << k << " theta " << with_theta;
    }
  }
}

TEST_F(FkTest, ZeroIncrementGivesTheBasePose) {
  const Skeleton& s = clip_->skeleton();
  FkWorkspace a(s), b(s);
  const int f = 200;
  ForwardKinematics(s, clip_->root_position(f), clip_->frame_rotations(f), &a);
  std::vector<double> zero(s.dof_map().num_dofs(), 0.0);
  PoseWithDofs(s, clip_->root_position(f), clip_->frame_rotations(f), zero.data(), &b);
  for (int p = 0; p < s.num_points(); ++p) EXPECT_EQ(a.positions[p], b.positions[p]);
}

TEST_F(FkTest, IncrementsAreRightMultipliedInTheJointFrame) {
  const Skeleton& s = clip_->skeleton();
  const int knee = s.JointIndex("LeftLeg");
  std::vector<double> theta(s.dof_map().num_dofs(), 0.0);
  theta[s.dof_map().joint_offset(knee)] = 0.3;
  FkWorkspace ws(s);
  PoseWithDofs(s, clip_->root_position(5), clip_->frame_rotations(5), theta.data(), &ws);
  const Quat expect = clip_->rotation(5, knee) * QuatExp(0.3 * s.dof_map().axes(knee)[0]);
  EXPECT_LT(testing::RotationDistance(ws.local_rotations[knee], expect), 1e-15);
}

TEST_F(FkTest, MotionFkMatchesPerFrameFk) {
  const Motion part = clip_->Slice(1, 21);
  const Skeleton& s = part.skeleton();
  std::vector<double> all(part.num_frames() * s.num_points() * 3);
  ForwardKinematicsMotion(part, all.data());
  FkWorkspace ws(s);
  ForwardKinematics(s, part.root_position(13), part.frame_rotations(13), &ws);
  for (int p = 0; p < s.num_points(); ++p) {
    const double* x = &all[(13 * s.num_points() + p) * 3];
    EXPECT_EQ(Vec3(x[0], x[1], x[2]), ws.positions[p]);
  }
}

TEST_F(FkTest, FeetAreNearTheGroundWhenStanding) {
  // A physical sanity check of units and frames: in the first frames of the
  // kick the actor stands, so the toes are within a few cm of the lowest
  // toe height of the clip and the head is 1.3-2.0 m above them (the
  // cgspeed conversion drops the thorax length, so CMU skeletons are short).
  const Skeleton& s = clip_->skeleton();
  const int toe_point = s.PointIndex("LeftToeBase_End");
  FkWorkspace ws(s);
  double lowest = 1e9;
  for (int f = 1; f < clip_->num_frames(); ++f) {
    ForwardKinematics(s, clip_->root_position(f), clip_->frame_rotations(f), &ws);
    lowest = std::min(lowest, ws.positions[toe_point].y);
  }
  ForwardKinematics(s, clip_->root_position(1), clip_->frame_rotations(1), &ws);
  const double toe = ws.positions[toe_point].y;
  const double head = ws.positions[s.PointIndex("Head_End")].y;
  EXPECT_LT(toe - lowest, 0.05);
  EXPECT_GT(head - toe, 1.3);
  EXPECT_LT(head - toe, 2.0);
}

}  // namespace
}  // namespace motionrecon

namespace motionrecon {
namespace {

TEST(Fk, CentreOfMassAtRestMatchesTheMassTableAndFollowsTheRoot) {
  const Motion m = ReadBvh(testing::DataPath("cmu_10_04_walk.bvh"));
  const Skeleton& s = m.skeleton();
  FkWorkspace ws(s);
  std::vector<Quat> rest(s.num_joints(), IdentityQuat());
  ForwardKinematics(s, Vec3(0.0), rest.data(), &ws);
  Vec3 expect(0.0);
  const auto rp = s.RestPositions();
  for (const auto& mass : s.segment_masses()) expect += mass.fraction * (rp[mass.joint] + mass.local_com);
  EXPECT_NEAR(glm::length(CentreOfMass(s, ws) - expect), 0.0, 1e-12);
  // Rotating and moving the whole body moves its centre of mass rigidly.
  const Quat turn = QuatExp(Vec3(0.2, 1.0, -0.3));
  rest[0] = turn;
  ForwardKinematics(s, Vec3(1.0, 2.0, 3.0), rest.data(), &ws);
  EXPECT_NEAR(glm::length(CentreOfMass(s, ws) - (Vec3(1.0, 2.0, 3.0) + turn * expect)), 0.0, 1e-12);
  // Per-frame and whole-motion versions agree.
  const Motion part = m.Slice(10, 13);
  std::vector<double> com(9);
  CentreOfMassMotion(part, com.data());
  ForwardKinematics(s, part.root_position(2), part.frame_rotations(2), &ws);
  EXPECT_EQ(Vec3(com[6], com[7], com[8]), CentreOfMass(s, ws));
}

TEST(Fk, WorkspaceOfAnotherSkeletonIsRejected) {
  const Motion m = ReadBvh(testing::FixturePath("two_joints.bvh"));
  const Motion kick = ReadBvh(testing::DataPath("cmu_10_05_soccer_kick.bvh"));
  FkWorkspace ws(m.skeleton());
  EXPECT_THROW(ForwardKinematics(kick.skeleton(), kick.root_position(0), kick.frame_rotations(0), &ws),
               InvalidArgument);
  const Skeleton fewer = m.skeleton().WithDofMap(DofMap(false, {{Vec3(1, 0, 0)}, {}}));
  EXPECT_THROW(PoseWithDofs(fewer, m.root_position(0), m.frame_rotations(0), nullptr, &ws), InvalidArgument);
}

TEST(Fk, CentreOfMassNeedsMasses) {
  const Motion m = ReadBvh(testing::FixturePath("two_joints.bvh"));
  FkWorkspace ws(m.skeleton());
  ForwardKinematics(m.skeleton(), m.root_position(0), m.frame_rotations(0), &ws);
  EXPECT_THROW(CentreOfMass(m.skeleton(), ws), InvalidArgument);
}

}  // namespace
}  // namespace motionrecon

namespace motionrecon {
namespace {

TEST(Fk, WorkspaceBelongsToItsSkeletonObject) {
  const Motion m = ReadBvh(testing::FixturePath("two_joints.bvh"));
  const Skeleton copy = m.skeleton();  // equal content, another object
  FkWorkspace ws(m.skeleton());
  EXPECT_NO_THROW(ForwardKinematics(m.skeleton(), m.root_position(0), m.frame_rotations(0), &ws));
  EXPECT_THROW(ForwardKinematics(copy, m.root_position(0), m.frame_rotations(0), &ws), InvalidArgument);
}

}  // namespace
}  // namespace motionrecon
