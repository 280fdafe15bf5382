#include "motionrecon/rotation.h"

#include <gtest/gtest.h>

#include <cmath>

#include "test_util.h"

namespace motionrecon {
namespace {

using testing::RandomQuat;
using testing::RandomVector;
using testing::RotationDistance;

TEST(Rotation, ExpLogRoundTripRandom) {
  std::mt19937 rng(1);
  for (int i = 0; i < 1000; ++i) {
    Vec3 v = RandomVector(rng, 1.0);
    if (glm::length(v) > 1.0) v = glm::normalize(v);
    v *= 3.0;  // |v| < pi
    const Vec3 back = QuatLog(QuatExp(v));
    EXPECT_NEAR(glm::length(back - v), 0.0, 1e-12);
  }
}

TEST(Rotation, ExpMatchesSingleAxisRotation) {
  const int axes[3] = {0, 1, 2};
  for (int a = 0; a < 3; ++a) {
    Vec3 v(0.0);
    v[a] = 0.7;
    const double angle = 0.7;
    EXPECT_LT(RotationDistance(QuatExp(v), QuatFromAxisAngles(&axes[a], &angle, 1)), 1e-15);
  }
  // A rotation of +90 deg about z takes x to y.
  const Vec3 y = Rotate(QuatExp(Vec3(0, 0, kPi / 2)), Vec3(1, 0, 0));
  EXPECT_NEAR(glm::length(y - Vec3(0, 1, 0)), 0.0, 1e-15);
}

TEST(Rotation, ExpOfZeroIsIdentity) {
  const Quat q = QuatExp(Vec3(0.0));
  EXPECT_EQ(q.w, 1.0);
  EXPECT_EQ(q.x, 0.0);
  EXPECT_EQ(q.y, 0.0);
  EXPECT_EQ(q.z, 0.0);
  const Vec3 v = QuatLog(IdentityQuat());
  EXPECT_EQ(glm::length(v), 0.0);
}

TEST(Rotation, NearZeroAngleExpLog) {
  for (double s : {1e-300, 1e-20, 1e-12, 1e-9, 1e-7, 1e-6, 1.0001e-6, 1e-4}) {
    const Vec3 v = s * glm::normalize(Vec3(0.3, -0.5, 0.8));
    const Quat q = QuatExp(v);
    EXPECT_NEAR(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z, 1.0, 1e-15) << s;
    EXPECT_NEAR(glm::length(QuatLog(q) - v) / s, 0.0, 1e-10) << s;
    // First order: q ~ (1, v / 2).
    EXPECT_NEAR(q.x, 0.5 * v.x, 1e-3 * s) << s;
  }
}

TEST(Rotation, NearPiLogStaysOnShortArc) {
  const Vec3 axis = glm::normalize(Vec3(1.0, 2.0, -0.5));
  for (double d : {1e-3, 1e-6, 1e-9, 1e-12}) {
    // Just below pi: log returns the same vector.
    const Vec3 below = (kPi - d) * axis;
    EXPECT_NEAR(glm::length(QuatLog(QuatExp(below)) - below), 0.0, 1e-9) << d;
    // Just above pi: the short arc is the opposite axis, angle 2 pi - |v|.
    const Vec3 above = (kPi + d) * axis;
    const Vec3 expect = -(kPi - d) * axis;
    EXPECT_NEAR(glm::length(QuatLog(QuatExp(above)) - expect), 0.0, 1e-9) << d;
    EXPECT_LE(glm::length(QuatLog(QuatExp(above))), kPi);
  }
  // Exactly pi: either axis sign is the same rotation, angle pi.
  const Vec3 at = QuatLog(Quat(0.0, axis.x, axis.y, axis.z));
  EXPECT_NEAR(glm::length(at), kPi, 1e-15);
}

TEST(Rotation, ShortArcLogOfNegatedQuaternion) {
  std::mt19937 rng(2);
  for (int i = 0; i < 200; ++i) {
    const Quat q = RandomQuat(rng);
    EXPECT_NEAR(glm::length(QuatLog(q) - QuatLog(-q)), 0.0, 1e-12);
    EXPECT_LE(glm::length(QuatLog(q)), kPi + 1e-12);
    EXPECT_GE(ShortArc(q).w, 0.0);
  }
}

TEST(Rotation, SlerpEndpointsAndMidpoint) {
  std::mt19937 rng(3);
  for (int i = 0; i < 100; ++i) {
    const Quat a = RandomQuat(rng), b = RandomQuat(rng);
    EXPECT_LT(RotationDistance(Slerp(a, b, 0.0), a), 1e-12);
    EXPECT_LT(RotationDistance(Slerp(a, b, 1.0), b), 1e-12);
    const Quat m = Slerp(a, b, 0.5);
    EXPECT_NEAR(AngleBetween(a, m), 0.5 * AngleBetween(a, b), 1e-12);
    EXPECT_NEAR(AngleBetween(m, b), 0.5 * AngleBetween(a, b), 1e-12);
  }
}

TEST(Rotation, SlerpTakesShortArc) {
  const Quat a = QuatExp(Vec3(0.0, 0.0, 0.1));
  const Quat b = -QuatExp(Vec3(0.0, 0.0, 0.3));  // same rotation as +, other hemisphere
  const Quat m = Slerp(a, b, 0.5);
  EXPECT_NEAR(AngleBetween(m, QuatExp(Vec3(0.0, 0.0, 0.2))), 0.0, 1e-12);
}

TEST(Rotation, SlerpNearlyEqualQuaternions) {
  const Quat a = QuatExp(Vec3(0.3, 0.2, 0.1));
  const Quat b = a * QuatExp(Vec3(1e-12, 0.0, 0.0));
  const Quat m = Slerp(a, b, 0.25);
  EXPECT_NEAR(m.w * m.w + m.x * m.x + m.y * m.y + m.z * m.z, 1.0, 1e-15);
  EXPECT_LT(AngleBetween(a, m), 1e-12);
}

TEST(Rotation, ComposeAppliesRightFirst) {
  const Quat a = QuatExp(Vec3(0, 0, kPi / 2)), b = QuatExp(Vec3(kPi / 2, 0, 0));
  const Vec3 v(0, 1, 0);
  EXPECT_NEAR(glm::length(Rotate(Compose(a, b), v) - Rotate(a, Rotate(b, v))), 0.0, 1e-15);
}

// exp(phi + delta) = exp(phi) exp(Jr(phi) delta), checked column by column
// with central differences.
void CheckRightJacobian(const Vec3& phi) {
  const Mat3 jr = RightJacobian(phi);
  const double h = 1e-6;
  for (int c = 0; c < 3; ++c) {
    Vec3 d(0.0);
    d[c] = h;
    const Quat base_inv = glm::conjugate(QuatExp(phi));
    const Vec3 plus = QuatLog(base_inv * QuatExp(phi + d));
    const Vec3 minus = QuatLog(base_inv * QuatExp(phi - d));
    const Vec3 numeric = (plus - minus) / (2.0 * h);
    EXPECT_NEAR(glm::length(numeric - jr[c]), 0.0, 1e-8) << "phi " << phi.x << " col " << c;
  }
}

TEST(Rotation, RightJacobianMatchesFiniteDifferences) {
  std::mt19937 rng(4);
  for (int i = 0; i < 50; ++i) CheckRightJacobian(RandomVector(rng, 1.5));
}

TEST(Rotation, RightJacobianAtIdentity) {
  CheckRightJacobian(Vec3(0.0));
  CheckRightJacobian(Vec3(1e-9, -2e-9, 0.5e-9));
  const Mat3 j = RightJacobian(Vec3(0.0));
  for (int c = 0; c < 3; ++c) EXPECT_EQ(glm::length(j[c] - Mat3(1.0)[c]), 0.0);
}

TEST(Rotation, RightJacobianNearPi) {
  CheckRightJacobian((kPi - 1e-3) * glm::normalize(Vec3(0.2, 0.9, -0.4)));
}

TEST(Rotation, SkewIsCrossProduct) {
  const Vec3 a(1.0, -2.0, 0.5), b(0.3, 0.7, -1.1);
  EXPECT_NEAR(glm::length(Skew(a) * b - glm::cross(a, b)), 0.0, 1e-15);
}

TEST(Rotation, EulerRoundTripAllOrders) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-kPi, kPi), m(-kPi / 2 + 1e-3, kPi / 2 - 1e-3);
  const int orders[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& axes : orders) {
    for (int i = 0; i < 200; ++i) {
      const double angles[3] = {u(rng), m(rng), u(rng)};
      const Quat q = QuatFromAxisAngles(axes, angles, 3);
      double back[3];
      ASSERT_TRUE(AxisAnglesFromQuat(q, axes, 3, nullptr, back));
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(back[c], angles[c], 1e-9);
    }
  }
}

TEST(Rotation, EulerMatchesMatrixProduct) {
  // R = Rz(a) Ry(b) Rx(c) as matrices, the BVH meaning of "Z Y X".
  const int axes[3] = {2, 1, 0};
  const double a[3] = {0.4, -0.3, 1.2};
  auto rz = [](double t) { return Mat3(Vec3(cos(t), sin(t), 0), Vec3(-sin(t), cos(t), 0), Vec3(0, 0, 1)); };
  auto ry = [](double t) { return Mat3(Vec3(cos(t), 0, -sin(t)), Vec3(0, 1, 0), Vec3(sin(t), 0, cos(t))); };
  auto rx = [](double t) { return Mat3(Vec3(1, 0, 0), Vec3(0, cos(t), sin(t)), Vec3(0, -sin(t), cos(t))); };
  const Mat3 expect = rz(a[0]) * ry(a[1]) * rx(a[2]);
  const Mat3 got = glm::mat3_cast(QuatFromAxisAngles(axes, a, 3));
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(glm::length(got[c] - expect[c]), 0.0, 1e-15);
}

TEST(Rotation, EulerNearGimbalLockReproducesRotation) {
  const int axes[3] = {2, 1, 0};
  for (double d : {0.0, 1e-12, 1e-8, 1e-5}) {
    const double angles[3] = {0.3, kPi / 2 - d, -0.2};
    const Quat q = QuatFromAxisAngles(axes, angles, 3);
    double back[3];
    ASSERT_TRUE(AxisAnglesFromQuat(q, axes, 3, nullptr, back));
    EXPECT_LT(AngleBetween(QuatFromAxisAngles(axes, back, 3), q), 1e-14) << d;
    ASSERT_TRUE(AxisAnglesFromQuat(q, axes, 3, angles, back));
    EXPECT_LT(AngleBetween(QuatFromAxisAngles(axes, back, 3), q), 1e-14) << d;
    // The outer angles are determined to ~1e-16 / d: at exact lock the
    // previous frame's split is kept, away from it the true angles return.
    if (d == 0.0 || d >= 1e-8) {
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(back[c], angles[c], 1e-7) << d;
    }
  }
}

TEST(Rotation, EulerFollowsPreviousBranchBeyondPi) {
  // A heading that turns continuously past 180 deg with the middle angle
  // past 90 deg: the canonical decomposition would jump, the previous-frame
  // branch does not.
  const int axes[3] = {2, 1, 0};
  double previous[3] = {0.1, 0.0, -0.1};
  for (int i = 0; i <= 400; ++i) {
    const double angles[3] = {0.1 + 0.01 * i, 0.012 * i, -0.1 + 0.005 * i};
    double back[3];
    ASSERT_TRUE(AxisAnglesFromQuat(QuatFromAxisAngles(axes, angles, 3), axes, 3, previous, back));
    for (int c = 0; c < 3; ++c) ASSERT_NEAR(back[c], angles[c], 1e-8) << i;
    std::copy(back, back + 3, previous);
  }
}

TEST(Rotation, EulerFewerAxes) {
  const int one[1] = {1};
  const double a1[1] = {0.8};
  double b1[1];
  ASSERT_TRUE(AxisAnglesFromQuat(QuatFromAxisAngles(one, a1, 1), one, 1, nullptr, b1));
  EXPECT_NEAR(b1[0], 0.8, 1e-15);
  const int two[2] = {2, 0};
  const double a2[2] = {-0.4, 1.1};
  double b2[2];
  ASSERT_TRUE(AxisAnglesFromQuat(QuatFromAxisAngles(two, a2, 2), two, 2, nullptr, b2));
  EXPECT_NEAR(b2[0], -0.4, 1e-12);
  EXPECT_NEAR(b2[1], 1.1, 1e-12);
  // A rotation with a component outside the channels is reported.
  EXPECT_FALSE(AxisAnglesFromQuat(QuatExp(Vec3(0.1, 0.2, 0.3)), one, 1, nullptr, b1));
  EXPECT_FALSE(AxisAnglesFromQuat(QuatExp(Vec3(0.1, 0.2, 0.3)), two, 2, nullptr, b2));
  EXPECT_TRUE(AxisAnglesFromQuat(IdentityQuat(), nullptr, 0, nullptr, nullptr));
  EXPECT_FALSE(AxisAnglesFromQuat(QuatExp(Vec3(0.1, 0, 0)), nullptr, 0, nullptr, nullptr));
}

TEST(Rotation, WxyzConversionUsesNamedMembers) {
  const double wxyz[4] = {0.5, -0.5, 0.5, 0.5};
  const Quat q = QuatFromWxyz(wxyz);
  EXPECT_EQ(q.w, 0.5);
  EXPECT_EQ(q.x, -0.5);
  double back[4];
  QuatToWxyz(q, back);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(back[i], wxyz[i]);
  const Quat id;  // GLM_FORCE_CTOR_INIT: identity
  EXPECT_EQ(id.w, 1.0);
}

}  // namespace
}  // namespace motionrecon
