#include "motionrecon/point_targets.h"

#include <gtest/gtest.h>

#include "motionrecon/bvh.h"
#include "motionrecon/forward_kinematics.h"
#include "motionrecon/status.h"
#include "test_util.h"

namespace motionrecon {
namespace {

std::vector<int> LegDofs(const Skeleton& s, const char* const* joints, int n) {
  std::vector<int> out;
  for (int i = 0; i < n; ++i) {
    const int j = s.JointIndex(joints[i]);
    for (int k = 0; k < s.dof_map().joint_dofs(j); ++k) out.push_back(s.dof_map().joint_offset(j) + k);
  }
  return out;
}

TEST(PointTargets, PutsTheToeOnItsTargetWithTheLegAlone) {
  const Motion m = ReadBvh(testing::DataPath("cmu_10_04_walk.bvh"));
  const Skeleton& s = m.skeleton();
  const char* leg[] = {"LeftUpLeg", "LeftLeg", "LeftFoot"};
  const std::vector<int> dofs = LegDofs(s, leg, 3);
  const int toe = s.PointIndex("LeftToeBase");
  FkWorkspace ws(s);
  std::vector<PointTarget> targets;
  for (int f : {20, 120, 300}) {
    ForwardKinematics(s, m.root_position(f), m.frame_rotations(f), &ws);
    targets.push_back({f, toe, ws.positions[toe] + Vec3(0.03, -0.02, 0.04)});
  }
  const auto change = SolvePointTargets(m, targets, dofs, 8, 1e-8);
  ASSERT_EQ(change.size(), targets.size() * dofs.size());
  const int n = s.dof_map().num_dofs();
  for (size_t t = 0; t < targets.size(); ++t) {
    std::vector<double> theta(n, 0.0);
    for (size_t k = 0; k < dofs.size(); ++k) theta[dofs[k]] = change[t * dofs.size() + k];
    PoseWithDofs(s, m.root_position(targets[t].frame), m.frame_rotations(targets[t].frame), theta.data(),
                 &ws);
    EXPECT_LT(glm::length(ws.positions[toe] - targets[t].target), 1e-6) << t;
    // The other leg and the trunk did not move.
    ForwardKinematics(s, m.root_position(targets[t].frame), m.frame_rotations(targets[t].frame), &ws);
    const Vec3 other = ws.positions[s.PointIndex("RightToeBase")];
    PoseWithDofs(s, m.root_position(targets[t].frame), m.frame_rotations(targets[t].frame), theta.data(),
                 &ws);
    EXPECT_LT(glm::length(ws.positions[s.PointIndex("RightToeBase")] - other), 1e-12);
  }
  // More damping, smaller change.
  const auto damped = SolvePointTargets(m, targets, dofs, 8, 1.0);
  double a = 0.0, b = 0.0;
  for (size_t i = 0; i < change.size(); ++i) a += change[i] * change[i], b += damped[i] * damped[i];
  EXPECT_LT(b, a);
}

TEST(PointTargets, TargetsOfOneFrameAreMetTogether) {
  const Motion m = ReadBvh(testing::DataPath("cmu_10_04_walk.bvh"));
  const Skeleton& s = m.skeleton();
  const char* leg[] = {"LeftUpLeg", "LeftLeg", "LeftFoot"};
  const std::vector<int> dofs = LegDofs(s, leg, 3);
  const int toe = s.PointIndex("LeftToeBase"), ankle = s.PointIndex("LeftFoot");
  FkWorkspace ws(s);
  ForwardKinematics(s, m.root_position(120), m.frame_rotations(120), &ws);
  // Keep the toe, raise the ankle by 2 cm: the leg rotates the foot.
  const std::vector<PointTarget> targets = {{120, toe, ws.positions[toe]},
                                            {120, ankle, ws.positions[ankle] + Vec3(0.0, 0.02, 0.0)}};
  const auto change = SolvePointTargets(m, targets, dofs, 10, 1e-9);
  for (size_t k = 0; k < dofs.size(); ++k) EXPECT_EQ(change[k], change[dofs.size() + k]);
  std::vector<double> theta(s.dof_map().num_dofs(), 0.0);
  for (size_t k = 0; k < dofs.size(); ++k) theta[dofs[k]] = change[k];
  PoseWithDofs(s, m.root_position(120), m.frame_rotations(120), theta.data(), &ws);
  // Both within 1 mm (one target alone would leave the other 2 cm off).
  EXPECT_LT(glm::length(ws.positions[toe] - targets[0].target), 1e-3);
  EXPECT_LT(glm::length(ws.positions[ankle] - targets[1].target), 1e-3);
}

TEST(PointTargets, BadInputIsAnError) {
  const Motion m = ReadBvh(testing::DataPath("cmu_10_04_walk.bvh"));
  const std::vector<int> dofs = {3, 4};
  EXPECT_THROW(SolvePointTargets(m, {{m.num_frames(), 0, Vec3(0.0)}}, dofs, 3, 1e-4), InvalidArgument);
  EXPECT_THROW(SolvePointTargets(m, {{0, -1, Vec3(0.0)}}, dofs, 3, 1e-4), InvalidArgument);
  EXPECT_THROW(SolvePointTargets(m, {{0, 0, Vec3(NAN)}}, dofs, 3, 1e-4), InvalidArgument);
  EXPECT_THROW(SolvePointTargets(m, {{0, 0, Vec3(0.0)}}, {999}, 3, 1e-4), InvalidArgument);
  EXPECT_THROW(SolvePointTargets(m, {{0, 0, Vec3(0.0)}}, dofs, 0, 1e-4), InvalidArgument);
  EXPECT_THROW(SolvePointTargets(m, {{0, 0, Vec3(0.0)}}, dofs, 3, -1.0), InvalidArgument);
}

}  // namespace
}  // namespace motionrecon
