#include "motionrecon/displacement_map.h"

#include <gtest/gtest.h>

#include <random>

#include "motionrecon/bvh.h"
#include "motionrecon/status.h"
#include "test_util.h"

namespace motionrecon {
namespace {

using testing::RotationDistance;

class DisplacementTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    a_ = new Motion(ReadBvh(testing::DataPath("cmu_10_01_soccer_kick.bvh")).Slice(1, 301));
    const Motion b = ReadBvh(testing::DataPath("cmu_10_02_soccer_kick.bvh")).Slice(1, 301);
    b_ = new Motion(b.WithSkeleton(a_->skeleton_ptr()));
  }
  static void TearDownTestSuite() {
    delete a_;
    delete b_;
  }
  static Motion* a_;
  static Motion* b_;
};
Motion* DisplacementTest::a_ = nullptr;
Motion* DisplacementTest::b_ = nullptr;

TEST_F(DisplacementTest, AddingTheDifferenceGivesTheMotionBackOnRealClips) {
  const Displacement d = DisplacementOf(*a_, *b_);
  const Motion back = AddDisplacement(*b_, d);
  for (int f = 0; f < a_->num_frames(); ++f) {
    EXPECT_NEAR(glm::length(back.root_position(f) - a_->root_position(f)), 0.0, 1e-12);
    for (int j = 0; j < a_->num_joints(); ++j) {
      ASSERT_LT(RotationDistance(back.rotation(f, j), a_->rotation(f, j)), 1e-12) << f << " " << j;
    }
  }
  // Full-angle, short-arc rotation vectors.
  for (const Vec3& v : d.rotations) EXPECT_LE(glm::length(v), kPi + 1e-12);
}

TEST_F(DisplacementTest, ZeroMapIsTheIdentity) {
  Displacement zero;
  zero.num_frames = b_->num_frames();
  zero.num_joints = b_->num_joints();
  zero.root.assign(zero.num_frames, Vec3(0.0));
  zero.rotations.assign(static_cast<size_t>(zero.num_frames) * zero.num_joints, Vec3(0.0));
  const Motion same = AddDisplacement(*b_, zero);
  for (int f = 0; f < b_->num_frames(); f += 17) {
    EXPECT_EQ(same.root_position(f), b_->root_position(f));
    for (int j = 0; j < b_->num_joints(); ++j)
      EXPECT_LT(RotationDistance(same.rotation(f, j), b_->rotation(f, j)), 1e-15);
  }
  const std::vector<double> zeros(static_cast<size_t>(b_->num_frames()) * 40, 0.0);
  const Motion same_dofs = AddDofDisplacement(*b_, zeros);
  EXPECT_LT(RotationDistance(same_dofs.rotation(100, 3), b_->rotation(100, 3)), 1e-15);
}

TEST_F(DisplacementTest, DofDisplacementOfInvertsAddDofDisplacement) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  std::vector<double> theta(static_cast<size_t>(b_->num_frames()) * 40);
  for (double& t : theta) t = u(rng);
  const Motion x = AddDofDisplacement(*b_, theta);
  const std::vector<double> back = DofDisplacementOf(x, *b_);
  for (size_t i = 0; i < theta.size(); ++i) ASSERT_NEAR(back[i], theta[i], 1e-12) << i;
}

TEST_F(DisplacementTest, SmoothedMapAppliedAtOtherTimes) {
  // Samples at 24 Hz of a displacement linear in time: the dense result at
  // 120 Hz is the reference plus exactly that displacement.
  const int n = 40;
  std::vector<double> times, theta;
  for (double t = 0.0; t <= b_->duration() + 1e-12; t += 1.0 / 24.0) {
    times.push_back(t);
    for (int k = 0; k < n; ++k) theta.push_back(0.01 * k * t - 0.02);
  }
  MultilevelBSpline::Options o;
  o.knot_spacing = 4.0 / 24.0;
  const Motion smooth = SmoothDofDisplacement(*b_, times, theta, {}, o);
  ASSERT_EQ(smooth.num_frames(), b_->num_frames());
  std::vector<double> expect(static_cast<size_t>(b_->num_frames()) * n);
  for (int f = 0; f < b_->num_frames(); ++f) {
    for (int k = 0; k < n; ++k) expect[f * n + k] = 0.01 * k * (f * b_->frame_time()) - 0.02;
  }
  const Motion direct = AddDofDisplacement(*b_, expect);
  for (int f = 0; f < b_->num_frames(); f += 7) {
    EXPECT_NEAR(glm::length(smooth.root_position(f) - direct.root_position(f)), 0.0, 1e-7);
    for (int j = 0; j < b_->num_joints(); ++j)
      EXPECT_LT(RotationDistance(smooth.rotation(f, j), direct.rotation(f, j)), 1e-7);
  }
  EXPECT_THROW(SmoothDofDisplacement(*b_, times, std::vector<double>(3), {}, o), InvalidArgument);
  MultilevelBSpline::Options short_domain = o;
  short_domain.end = 1.0;
  EXPECT_THROW(SmoothDofDisplacement(*b_, times, theta, {}, short_domain), InvalidArgument);
}

TEST_F(DisplacementTest, MismatchedMotionsAreRejected) {
  EXPECT_THROW(DisplacementOf(*a_, b_->Slice(0, 10)), InvalidArgument);
  const Motion other = ReadBvh(testing::FixturePath("two_joints.bvh"));
  EXPECT_THROW(DisplacementOf(other, other.Slice(0, 1)), InvalidArgument);
  EXPECT_THROW(AddDofDisplacement(*b_, std::vector<double>(5)), InvalidArgument);
}

}  // namespace
}  // namespace motionrecon
