#include "motionrecon/camera.h"

#include <gtest/gtest.h>

#include "test_util.h"

namespace motionrecon {
namespace {

// Central differences of Project with respect to p, r, gamma and root_image.
void CheckJacobians(const Camera& cam, double f, const Vec3& p, const std::string& label) {
  Vec2 u;
  ProjectionJacobians j;
  ASSERT_TRUE(Project(cam, f, p, &u, &j)) << label;
  const double h = 1e-6;
  auto project = [&](Camera c, Vec3 q) {
    Vec2 out;
    EXPECT_TRUE(Project(c, f, q, &out));
    return out;
  };
  for (int k = 0; k < 3; ++k) {
    Vec3 d(0.0);
    d[k] = h;
    const Vec2 dp = (project(cam, p + d) - project(cam, p - d)) / (2 * h);
    Camera a = cam, b = cam;
    a.rotation += d;
    b.rotation -= d;
    const Vec2 dr = (project(a, p) - project(b, p)) / (2 * h);
    for (int row = 0; row < 2; ++row) {
      EXPECT_NEAR(j.d_point[row][k], dp[row], 1e-8) << label << " dp " << row << k;
      EXPECT_NEAR(j.d_rotation[row][k], dr[row], 1e-8) << label << " dr " << row << k;
    }
  }
  Camera a = cam, b = cam;
  a.gamma += h;
  b.gamma -= h;
  const Vec2 dg = (project(a, p) - project(b, p)) / (2 * h);
  EXPECT_NEAR(j.d_gamma[0], dg[0], 1e-8) << label;
  EXPECT_NEAR(j.d_gamma[1], dg[1], 1e-8) << label;
  a = cam;
  a.root_image += Vec2(0.25, -0.5);
  EXPECT_NEAR(glm::length(project(a, p) - u - Vec2(0.25, -0.5)), 0.0, 1e-15) << label;
}

TEST(Camera, ConventionLooksDownMinusZ) {
  Camera cam;
  cam.gamma = 4.0;
  Vec2 u;
  ASSERT_TRUE(Project(cam, kWeakPerspective, Vec3(1.0, 2.0, 0.0), &u));
  EXPECT_NEAR(glm::length(u - Vec2(0.25, 0.5)), 0.0, 1e-15);  // x right, y up, scale 1/gamma
  // Perspective: a point nearer the camera (+z) looks bigger than the same
  // offset farther away (-z).
  Vec2 near_u, far_u;
  ASSERT_TRUE(Project(cam, 2.0, Vec3(1.0, 0.0, 0.5), &near_u));
  ASSERT_TRUE(Project(cam, 2.0, Vec3(1.0, 0.0, -0.5), &far_u));
  EXPECT_GT(near_u.x, 0.25);
  EXPECT_LT(far_u.x, 0.25);
  EXPECT_NEAR(near_u.x, 1.0 / (4.0 - 0.25), 1e-15);
  // Turning the camera 90 deg about y (world -> camera) moves world +z to camera +x.
  cam.rotation = Vec3(0.0, kPi / 2, 0.0);
  ASSERT_TRUE(Project(cam, kWeakPerspective, Vec3(0.0, 0.0, 1.0), &u));
  EXPECT_NEAR(u.x, 0.25, 1e-15);
}

TEST(Camera, JacobiansMatchFiniteDifferencesWeakAndPerspective) {
  std::mt19937 rng(11);
  for (double f : {kWeakPerspective, 1.5, 4.0}) {
    for (int i = 0; i < 20; ++i) {
      Camera cam;
      cam.rotation = testing::RandomVector(rng, 1.5);
      cam.gamma = 2.0 + i * 0.1;
      cam.root_image = Vec2(0.1, -0.2);
      CheckJacobians(cam, f, testing::RandomVector(rng, 0.8), "f " + std::to_string(f));
    }
  }
}

TEST(Camera, JacobiansAtIdentityRotation) {
  Camera cam;
  cam.gamma = 3.0;
  CheckJacobians(cam, 2.0, Vec3(0.3, -0.4, 0.2), "identity");
  CheckJacobians(cam, kWeakPerspective, Vec3(0.3, -0.4, 0.2), "identity weak");
}

TEST(Camera, JacobiansNearPiRotation) {
  Camera cam;
  cam.rotation = (kPi - 1e-4) * glm::normalize(Vec3(0.2, 1.0, 0.1));
  cam.gamma = 3.0;
  CheckJacobians(cam, 2.5, Vec3(0.3, -0.4, 0.2), "near pi");
}

TEST(Camera, PointsBehindTheCameraAreRejected) {
  Camera cam;
  cam.gamma = 2.0;
  Vec2 u;
  EXPECT_FALSE(Project(cam, 1.0, Vec3(0.0, 0.0, 2.0), &u));  // at the camera centre
  EXPECT_FALSE(Project(cam, 1.0, Vec3(0.0, 0.0, 3.0), &u));  // behind it
  EXPECT_TRUE(Project(cam, 1.0, Vec3(0.0, 0.0, 1.9), &u));
  cam.gamma = 0.0;
  EXPECT_FALSE(Project(cam, kWeakPerspective, Vec3(0.0), &u));
}

}  // namespace
}  // namespace motionrecon
