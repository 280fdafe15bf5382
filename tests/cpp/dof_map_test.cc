// The DOF map (cpp/include/motionrecon/dof_map.h): the layout of theta, the increments
// B_j theta_j, the checks on the axes and the description.
#include "motionrecon/dof_map.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "motionrecon/status.h"

namespace motionrecon {
namespace {

TEST(DofMap, LaysOutTheRootTranslationThenEachJointInOrder) {
  const std::vector<std::vector<Vec3>> axes = {
      {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)}, {}, {Vec3(0, 0, 2)}, {Vec3(1, 0, 0), Vec3(0, 1, 0)}};
  const DofMap with_root(true, axes), without(false, axes);
  EXPECT_EQ(with_root.num_dofs(), 3 + 3 + 0 + 1 + 2);
  EXPECT_EQ(without.num_dofs(), 6);
  EXPECT_EQ(with_root.num_joints(), 4);
  EXPECT_EQ(with_root.joint_offset(0), 3);
  EXPECT_EQ(with_root.joint_offset(2), 6);
  EXPECT_EQ(with_root.joint_offset(3), 7);
  EXPECT_EQ(without.joint_offset(0), 0);
  EXPECT_EQ(without.joint_offset(3), 4);
  EXPECT_EQ(with_root.joint_dofs(1), 0);
  EXPECT_EQ(with_root.axes(2)[0], Vec3(0, 0, 1));  // normalised
}

TEST(DofMap, JointIncrementIsTheAxesTimesTheJointsValues) {
  const Vec3 a = glm::normalize(Vec3(1, 2, 0)), b = glm::normalize(Vec3(0, 1, -1));
  const DofMap m(true, {{Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)}, {a, b}, {Vec3(0, 0, 1)}});
  const std::vector<double> theta = {9, 9, 9, 0.1, -0.2, 0.3, 0.4, -0.5, 0.7};
  const Vec3 root = m.JointIncrement(0, theta.data());
  EXPECT_EQ(root, Vec3(0.1, -0.2, 0.3));  // a ball joint: its three values
  const Vec3 two = m.JointIncrement(1, theta.data());
  const Vec3 expected = 0.4 * a - 0.5 * b;
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(two[k], expected[k], 1e-15);
  EXPECT_EQ(m.JointIncrement(2, theta.data()), Vec3(0, 0, 0.7));
}

TEST(DofMap, RefusesAxesThatAreNoBasis) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<std::vector<std::vector<Vec3>>> bad = {
      {{Vec3(0.0)}},                                                   // zero
      {{Vec3(nan, 0, 0)}},                                             // not finite
      {{}, {Vec3(1, 0, 0), Vec3(-2, 0, 0)}},                           // parallel
      {{Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0)}},                 // in one plane
      {{Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(1, 1, 1)}},  // four
  };
  for (const auto& axes : bad) {
    try {
      DofMap(false, axes);
      ADD_FAILURE() << "accepted axes of joint " << axes.size() - 1;
    } catch (const InvalidArgument& e) {
      // The message names the joint (its index; the Python layer names it).
      EXPECT_NE(std::string(e.what()).find("joint " + std::to_string(axes.size() - 1)), std::string::npos)
          << e.what();
    }
  }
}

TEST(DofMap, DescribesEachJointWithDof) {
  const DofMap m(true, {{Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)}, {}, {Vec3(0, 0, 1)}});
  const std::string d = m.Describe({"Hips", "Spine", "Knee"});
  EXPECT_EQ(d.rfind("7 DOF", 0), 0u) << d;
  EXPECT_NE(d.find("root translation: 3"), std::string::npos) << d;
  EXPECT_NE(d.find("Hips: 3"), std::string::npos) << d;
  EXPECT_EQ(d.find("Spine"), std::string::npos) << d;  // no DOF, not listed
  EXPECT_NE(d.find("Knee: 1 (hinge about 0 0 1)"), std::string::npos) << d;
}

}  // namespace
}  // namespace motionrecon
