#include "motionrecon/motion.h"

#include <gtest/gtest.h>

#include <limits>
#include <vector>

#include "motionrecon/bvh.h"
#include "motionrecon/status.h"
#include "test_util.h"

namespace motionrecon {
namespace {

using testing::RotationDistance;

class MotionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    clip_ = new Motion(ReadBvh(testing::DataPath("cmu_10_05_soccer_kick.bvh")));
  }
  static void TearDownTestSuite() { delete clip_; }
  // Poses from other frames of the clip (pose i's joints from frame (stride i + offset) mod
  // frames) and per-joint times at[i] + j / spread frames, clamped to the clip.
  static void PosesAndTimes(const std::vector<double>& at, int stride, int offset, double spread,
                            std::vector<Quat>* poses, std::vector<double>* times) {
    const int frames = clip_->num_frames();
    for (size_t i = 0; i < at.size(); ++i) {
      for (int j = 0; j < clip_->num_joints(); ++j) {
        poses->push_back(clip_->rotation((stride * static_cast<int>(i) + offset) % frames, j));
        times->push_back(std::min((at[i] + j / spread) * clip_->frame_time(), clip_->duration()));
      }
    }
  }
  static Motion* clip_;
};
Motion* MotionTest::clip_ = nullptr;

TEST_F(MotionTest, SliceKeepsFramesAndRate) {
  const Motion s = clip_->Slice(1, 11);
  EXPECT_EQ(s.num_frames(), 10);
  EXPECT_EQ(s.frame_time(), clip_->frame_time());
  EXPECT_EQ(s.root_position(0), clip_->root_position(1));
  EXPECT_EQ(s.rotation(9, 4), clip_->rotation(10, 4));
  EXPECT_THROW(clip_->Slice(5, 5), InvalidArgument);
  EXPECT_THROW(clip_->Slice(0, clip_->num_frames() + 1), InvalidArgument);
  EXPECT_THROW(clip_->Slice(-1, 3), InvalidArgument);
}

TEST_F(MotionTest, SampleAtFrameTimesReproducesFrames) {
  std::vector<double> times;
  for (int f = 0; f < clip_->num_frames(); f += 37) times.push_back(f * clip_->frame_time());
  const Motion s = clip_->SampleAt(times, 0.5);
  for (size_t i = 0; i < times.size(); ++i) {
    const int f = static_cast<int>(i) * 37;
    EXPECT_NEAR(glm::length(s.root_position(i) - clip_->root_position(f)), 0.0, 1e-12);
    for (int j = 0; j < clip_->num_joints(); ++j) {
      EXPECT_LT(RotationDistance(s.rotation(i, j), clip_->rotation(f, j)), 1e-9);
    }
  }
}

TEST_F(MotionTest, SampleBetweenFramesInterpolates) {
  const double dt = clip_->frame_time();
  const Motion s = clip_->SampleAt({100.25 * dt}, dt);
  const Vec3 expect = 0.75 * clip_->root_position(100) + 0.25 * clip_->root_position(101);
  EXPECT_NEAR(glm::length(s.root_position(0) - expect), 0.0, 1e-12);
  for (int j = 0; j < clip_->num_joints(); ++j) {
    const Quat a = clip_->rotation(100, j), b = clip_->rotation(101, j);
    EXPECT_NEAR(AngleBetween(a, s.rotation(0, j)), 0.25 * AngleBetween(a, b), 1e-9);
  }
}

TEST_F(MotionTest, SampleOutsideTheClipIsAnError) {
  EXPECT_THROW(clip_->SampleAt({-0.01}, 0.1), InvalidArgument);
  EXPECT_THROW(clip_->SampleAt({clip_->duration() + 0.01}, 0.1), InvalidArgument);
  EXPECT_THROW(clip_->SampleAt({NAN}, 0.1), InvalidArgument);
  EXPECT_THROW(clip_->SampleAt({}, 0.1), InvalidArgument);
  EXPECT_NO_THROW(clip_->SampleAt({clip_->duration() + 1e-12}, 0.1));
}

TEST_F(MotionTest, SamplePerJointTakesEachJointAtItsOwnTime) {
  const int nj = clip_->num_joints();
  const double dt = clip_->frame_time();
  // Output frame i: joint j at (10 + 3 i + j / 7) frames, so joints differ.
  std::vector<double> times;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < nj; ++j) times.push_back((10.0 + 3 * i + j / 7.0) * dt);
  }
  const Motion s = clip_->SamplePerJoint(times, 0.25);
  ASSERT_EQ(s.num_frames(), 4);
  EXPECT_EQ(s.frame_time(), 0.25);
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < nj; ++j) {
      const Motion one = clip_->SampleAt({times[i * nj + j]}, dt);
      EXPECT_LT(RotationDistance(s.rotation(i, j), one.rotation(0, j)), 1e-12) << i << " " << j;
      if (j == 0) EXPECT_NEAR(glm::length(s.root_position(i) - one.root_position(0)), 0.0, 1e-12);
    }
  }
  // The same time for every joint is SampleAt.
  std::vector<double> same(static_cast<size_t>(nj), 50.5 * dt);
  const Motion a = clip_->SamplePerJoint(same, dt), b = clip_->SampleAt({50.5 * dt}, dt);
  for (int j = 0; j < nj; ++j) EXPECT_LT(RotationDistance(a.rotation(0, j), b.rotation(0, j)), 1e-15);
  EXPECT_THROW(clip_->SamplePerJoint(std::vector<double>(nj + 1, 0.0), dt), InvalidArgument);
  EXPECT_THROW(clip_->SamplePerJoint({}, dt), InvalidArgument);
  std::vector<double> outside(static_cast<size_t>(nj), 0.0);
  outside[3] = clip_->duration() + 1.0;
  EXPECT_THROW(clip_->SamplePerJoint(outside, dt), InvalidArgument);
  EXPECT_THROW(clip_->SamplePerJoint(same, 0.0), InvalidArgument);
}

TEST_F(MotionTest, ShiftedAnglesAreTheAnglesToTheShiftedSamples) {
  const double dt = clip_->frame_time();
  const int last = clip_->num_frames() - 1;
  // Poses from other frames of the clip; times near both ends so that shifts clamp, one on
  // a frame exactly (u = 0) and the rest between frames.
  std::vector<Quat> poses;
  std::vector<double> times;
  PosesAndTimes({0.3, 2.0, 40.25, 41.0, last - 1.6, static_cast<double>(last)}, 7, 3, 11.0, &poses, &times);
  const int n = 4;
  const std::vector<double> got = clip_->ShiftedAngles(poses, times, n);
  ASSERT_EQ(got.size(), (2 * n + 1) * poses.size());
  double largest = 0.0;
  for (int s = -n; s <= n; ++s) {
    std::vector<double> shifted(times);
    for (double& t : shifted) t = std::min(std::max(t + s * dt, 0.0), clip_->duration());
    const Motion m = clip_->SamplePerJoint(shifted, dt);
    for (size_t e = 0; e < poses.size(); ++e) {
      const double want = AngleBetween(poses[e], m.rotations()[e]);
      largest = std::max(largest, want);
      EXPECT_NEAR(got[(s + n) * poses.size() + e], want, 1e-7) << s << " " << e;
    }
  }
  EXPECT_GT(largest, 0.1);                                   // the poses are not the samples themselves
  EXPECT_EQ(clip_->ShiftedAngles(poses, times, n, 2), got);  // threads change nothing
  // Steps other than a frame: each shifted time has its own fraction.
  const double step = 0.37 * dt;
  const std::vector<double> fine = clip_->ShiftedAngles(poses, times, n, 1, step);
  for (int s = -n; s <= n; ++s) {
    std::vector<double> shifted(times);
    for (double& t : shifted) t = std::min(std::max(t + s * step, 0.0), clip_->duration());
    const Motion m = clip_->SamplePerJoint(shifted, dt);
    for (size_t e = 0; e < poses.size(); ++e) {
      EXPECT_NEAR(fine[(s + n) * poses.size() + e], AngleBetween(poses[e], m.rotations()[e]), 1e-7) << s;
    }
  }
  EXPECT_THROW(clip_->ShiftedAngles(poses, times, n, 1, -dt), InvalidArgument);
  EXPECT_THROW(clip_->ShiftedAngles(poses, std::vector<double>(times.size() - 1, 0.0), n), InvalidArgument);
  EXPECT_THROW(clip_->ShiftedAngles(poses, times, -1), InvalidArgument);
  std::vector<double> outside(times);
  outside[5] = clip_->duration() + 1.0;
  EXPECT_THROW(clip_->ShiftedAngles(poses, outside, n), InvalidArgument);
}

TEST_F(MotionTest, ShiftedPriorCostsSumTheHuberOfTheAnglesPerGroup) {
  const int nj = clip_->num_joints();
  const double dt = clip_->frame_time();
  const int last = clip_->num_frames() - 1;
  std::vector<Quat> poses;
  std::vector<double> times;
  const int frames = 4;
  PosesAndTimes({0.0, 5.5, 20.25, last - 0.5}, 11, 5, 7.0, &poses, &times);
  // Two groups in a pattern, the root and every fifth joint left out.
  std::vector<int> groups(nj);
  for (int j = 0; j < nj; ++j) groups[j] = (j == 0 || j % 5 == 0) ? -1 : j % 2;
  const int n = 3, shifts = 2 * n + 1;
  const std::vector<double> angles = clip_->ShiftedAngles(poses, times, n, 1, 0.6 * dt);
  for (double c : {0.0, 0.1, std::numeric_limits<double>::infinity()}) {
    const std::vector<double> got = clip_->ShiftedPriorCosts(poses, times, n, groups, 2, c, 1, 0.6 * dt);
    ASSERT_EQ(got.size(), static_cast<size_t>(2 * shifts * frames));
    int beyond = 0;
    for (int g = 0; g < 2; ++g) {
      for (int s = 0; s < shifts; ++s) {
        for (int i = 0; i < frames; ++i) {
          double want = 0.0;
          for (int j = 0; j < nj; ++j) {
            if (groups[j] != g) continue;
            const double a = angles[(static_cast<size_t>(s) * frames + i) * nj + j];
            beyond += c > 0.0 && a > c;
            want += (c > 0.0 && a > c) ? 2.0 * c * a - c * c : a * a;  // (inf: a^2)
          }
          EXPECT_NEAR(got[(static_cast<size_t>(g) * shifts + s) * frames + i], want, 1e-12 * (1.0 + want))
              << g << " " << s << " " << i << " " << c;
        }
      }
    }
    if (c == 0.1) EXPECT_GT(beyond, 10);  // both sides of the Huber's corner are tried
    EXPECT_EQ(clip_->ShiftedPriorCosts(poses, times, n, groups, 2, c, 2, 0.6 * dt), got);  // threads
  }
  std::vector<int> bad(groups);
  bad[3] = 2;
  EXPECT_THROW(clip_->ShiftedPriorCosts(poses, times, n, bad, 2, 0.1), InvalidArgument);
  bad[3] = -2;
  EXPECT_THROW(clip_->ShiftedPriorCosts(poses, times, n, bad, 2, 0.1), InvalidArgument);
  EXPECT_THROW(clip_->ShiftedPriorCosts(poses, times, n, std::vector<int>(nj - 1, 0), 2, 0.1),
               InvalidArgument);
  EXPECT_THROW(clip_->ShiftedPriorCosts(poses, times, n, groups, 2, -0.1), InvalidArgument);
  EXPECT_THROW(clip_->ShiftedPriorCosts(poses, times, -1, groups, 2, 0.1), InvalidArgument);
}

TEST_F(MotionTest, ResampleCountsFramesOverTheDuration) {
  const Motion r = clip_->Resample(30.0);
  EXPECT_EQ(r.num_frames(), static_cast<int>(std::floor(clip_->duration() * 30.0 + 1e-9)) + 1);
  EXPECT_DOUBLE_EQ(r.fps(), 30.0);
  // Frame 3 of the 30 Hz motion is at 0.1 s = frame 12.0006 of the 120 Hz clip.
  const Motion direct = clip_->SampleAt({0.1}, 1.0);
  EXPECT_LT(RotationDistance(r.rotation(3, 7), direct.rotation(0, 7)), 1e-12);
  EXPECT_THROW(clip_->Resample(0.0), InvalidArgument);
}

TEST_F(MotionTest, ValidatesInput) {
  const auto& s = clip_->skeleton_ptr();
  const int j = s->num_joints();
  std::vector<Quat> rots(j, IdentityQuat());
  EXPECT_NO_THROW(Motion(s, 0.01, {Vec3(0.0)}, rots));
  EXPECT_THROW(Motion(s, 0.0, {Vec3(0.0)}, rots), InvalidArgument);
  EXPECT_THROW(Motion(s, 0.01, {}, {}), InvalidArgument);
  EXPECT_THROW(Motion(s, 0.01, {Vec3(0.0), Vec3(0.0)}, rots), InvalidArgument);
  EXPECT_THROW(Motion(nullptr, 0.01, {Vec3(0.0)}, rots), InvalidArgument);
  EXPECT_THROW(Motion(s, 0.01, {Vec3(NAN)}, rots), InvalidArgument);
  auto bad = rots;
  bad[3] = Quat(2.0, 0.0, 0.0, 0.0);
  try {
    Motion(s, 0.01, {Vec3(0.0)}, bad);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("rotations[0, 3]"), std::string::npos) << e.what();
  }
  bad[3] = Quat(1.00001, 0.0, 0.0, 0.0);  // nearly unit: normalised
  const Motion m(s, 0.01, {Vec3(0.0)}, bad);
  EXPECT_DOUBLE_EQ(m.rotation(0, 3).w, 1.0);
}

}  // namespace
}  // namespace motionrecon

namespace motionrecon {
namespace {

TEST(Motion, ResampleRefusesAbsurdRates) {
  const Motion m = ReadBvh(testing::FixturePath("two_joints.bvh"));
  EXPECT_THROW(m.Resample(1e12), InvalidArgument);
}

// Two problems of 3 states over 4 frames: one whose cheap states force a move (at a price),
// one that must stay (the move is not allowed); the least-cost paths by hand.
TEST(Motion, BestStatePathsFindsTheCheapestPaths) {
  const double inf = std::numeric_limits<double>::infinity();
  // cost[(p * 3 + s) * 4 + k]
  std::vector<double> cost = {0,   0, 5, 5,   // problem 0, state 0: cheap early
                              5,   5, 6, 5,   //            state 1
                              5,   5, 0, 0,   //            state 2: cheap late (two steps away)
                              0,   0, 3, 3,   // problem 1, state 0
                              5,   1, 1, 1,   //            state 1
                              inf, 9, 9, 9};  //         state 2: out at frame 0
  const std::vector<int> steps = {-1, 0, 1};
  const std::vector<double> trans = {0.5, 0.0, 0.5};
  std::vector<char> allowed(2 * 4 * 3, 1);
  for (int k = 0; k < 4; ++k) allowed[(1 * 4 + k) * 3 + 2] = 0;  // problem 1 may not move up (+1)
  const std::vector<int> path = BestStatePaths(cost, 2, 3, 4, allowed, steps, trans);
  // Problem 0: 0, 1 (cost 5 + 0.5), 2 (0 + 0.5), 2 = 6 against 0, 0, 1, 2 (7) and staying at
  // 0 or at 2 (10).
  EXPECT_EQ(std::vector<int>(path.begin(), path.begin() + 4), (std::vector<int>{0, 1, 2, 2}));
  // Problem 1: 0, 0, 1, 1 would cost 2.5 but may not move up; 0, 0, 0, 0 (6) beats 1, 1, 1, 1 (8).
  EXPECT_EQ(std::vector<int>(path.begin() + 4, path.end()), (std::vector<int>{0, 0, 0, 0}));
  allowed.assign(allowed.size(), 1);
  const std::vector<int> free = BestStatePaths(cost, 2, 3, 4, allowed, steps, trans);
  EXPECT_EQ(std::vector<int>(free.begin() + 4, free.end()), (std::vector<int>{0, 0, 1, 1}));
  EXPECT_THROW(BestStatePaths(cost, 2, 3, 5, allowed, steps, trans), InvalidArgument);
  EXPECT_THROW(BestStatePaths(cost, 2, 3, 4, allowed, steps, {0.5}), InvalidArgument);
}

}  // namespace
}  // namespace motionrecon
