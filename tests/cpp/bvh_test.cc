#include "motionrecon/bvh.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "motionrecon/forward_kinematics.h"
#include "motionrecon/status.h"
#include "test_util.h"

namespace motionrecon {
namespace {

using testing::DataPath;
using testing::FixturePath;
using testing::RawRows;
using testing::ReadText;
using testing::TmpPath;

TEST(Bvh, ReadsHandWrittenFixture) {
  const Motion m = ReadBvh(FixturePath("two_joints.bvh"));
  const Skeleton& s = m.skeleton();
  ASSERT_EQ(s.num_joints(), 2);
  ASSERT_EQ(s.num_end_sites(), 1);
  EXPECT_EQ(s.end_site(0).name, "Arm_End");
  EXPECT_EQ(s.joint(1).channels.size(), 3u);
  EXPECT_EQ(s.joint(1).channels[0], Channel::kZrotation);
  EXPECT_DOUBLE_EQ(s.file_unit(), 1.0);  // 2 units tall: metres
  EXPECT_EQ(m.frame_time(), 0.04);
  ASSERT_EQ(m.num_frames(), 2);
  // Frame 1: root at (1, 2, 3) turned 90 deg about z; Arm turned another 90.
  FkWorkspace ws(s);
  ForwardKinematics(s, m.root_position(1), m.frame_rotations(1), &ws);
  EXPECT_NEAR(glm::length(ws.positions[0] - Vec3(1, 2, 3)), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(ws.positions[1] - Vec3(1, 3, 3)), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(ws.positions[2] - Vec3(1, 1, 3)), 0.0, 1e-12);
}

// One- and two-channel joints, a joint with two End Sites, a root with
// shuffled position channels and an OFFSET, and a frame time of many digits.
TEST(Bvh, BranchesFixture) {
  const std::string text = ReadText(FixturePath("branches.bvh"));
  const Motion m = ParseBvh(text, "branches.bvh");
  const Skeleton& s = m.skeleton();
  ASSERT_EQ(s.num_end_sites(), 3);
  EXPECT_EQ(s.end_site(1).name, "Chest_End");
  EXPECT_EQ(s.end_site(2).name, "Chest_End2");
  EXPECT_EQ(m.frame_time(), 0.033333333333333333);
  // Frame 1: channels Z X Y = 0.5 1 0 -> root at OFFSET + (1, 0, 0.5); heading 90 deg about y.
  EXPECT_NEAR(glm::length(m.root_position(1) - Vec3(1.0, 0.9, 0.5)), 0.0, 1e-12);
  FkWorkspace ws(s);
  ForwardKinematics(s, m.root_position(1), m.frame_rotations(1), &ws);
  // Knee: -45 deg about x, after the root's 90 deg about y; the foot swings forward.
  const Vec3 knee = ws.positions[s.PointIndex("Knee")];
  const Vec3 foot = ws.positions[s.PointIndex("Knee_End")];
  EXPECT_NEAR(glm::length(knee - Vec3(1.0, 0.45, 0.5)), 0.0, 1e-12);
  const Vec3 shin = Rotate(QuatExp(Vec3(0, kPi / 2, 0)) * QuatExp(Vec3(-kPi / 4, 0, 0)), Vec3(0, -0.45, 0));
  EXPECT_NEAR(glm::length(foot - (knee + shin)), 0.0, 1e-12);
  const Motion back = ParseBvh(FormatBvh(m), "again");
  for (int f = 0; f < m.num_frames(); ++f) {
    for (int j = 0; j < s.num_joints(); ++j) {
      EXPECT_LT(testing::RotationDistance(back.rotation(f, j), m.rotation(f, j)), 1e-9);
    }
    EXPECT_NEAR(glm::length(back.root_position(f) - m.root_position(f)), 0.0, 1e-9);
  }
  EXPECT_NE(FormatBvh(m).find("Frame Time: 0.03333333333333333\n"), std::string::npos);
  EXPECT_NE(FormatBvh(m).find("CHANNELS 2 Yrotation Zrotation"), std::string::npos);
}

TEST(Bvh, ExplicitScaleMultipliesLengths) {
  const Motion m = ReadBvh(FixturePath("two_joints.bvh"), 0.01);
  EXPECT_EQ(m.skeleton().offset(1), Vec3(0.01, 0, 0));
  EXPECT_NEAR(glm::length(m.root_position(1) - Vec3(0.01, 0.02, 0.03)), 0.0, 1e-15);
  EXPECT_THROW(ReadBvh(FixturePath("two_joints.bvh"), -1.0), InvalidArgument);
}

TEST(Bvh, FrameTimeIsKeptExactly) {
  const std::string path = DataPath("cmu_10_04_walk.bvh");
  const Motion m = ReadBvh(path);
  EXPECT_EQ(m.frame_time(), 0.0083333);
  EXPECT_NE(FormatBvh(m).find("Frame Time: 0.0083333\n"), std::string::npos);
}

// Every channel value of every shipped clip survives write -> read.
TEST(Bvh, RoundTripReproducesEveryChannelOfEveryShippedClip) {
  for (const auto& clip : testing::ShippedClips()) {
    const std::string original = ReadText(DataPath(clip));
    const Motion m = ParseBvh(original, clip);
    const std::string path = TmpPath("rt_" + clip);
    WriteBvh(m, path);
    const std::string written = ReadText(path);
    const auto a = RawRows(original), b = RawRows(written);
    ASSERT_EQ(a.size(), b.size()) << clip;
    double worst = 0.0;
    for (size_t f = 0; f < a.size(); ++f) {
      ASSERT_EQ(a[f].size(), b[f].size()) << clip << " frame " << f;
      for (size_t c = 0; c < a[f].size(); ++c) worst = std::max(worst, std::abs(a[f][c] - b[f][c]));
    }
    // The clips print 4 decimals, we print 6: all that may differ is round-off.
    EXPECT_LT(worst, 2e-6) << clip;
    // And reading the written file gives the same motion and skeleton.
    const Motion back = ReadBvh(path);
    ASSERT_TRUE(back.skeleton().SameTopology(m.skeleton()));
    EXPECT_EQ(back.frame_time(), m.frame_time());
    for (int j = 0; j < m.num_joints(); ++j) {
      EXPECT_NEAR(glm::length(back.skeleton().offset(j) - m.skeleton().offset(j)), 0.0, 1e-8);
    }
    for (int e = 0; e < m.skeleton().num_end_sites(); ++e) {
      EXPECT_NEAR(glm::length(back.skeleton().end_site(e).offset - m.skeleton().end_site(e).offset), 0.0,
                  1e-8);
    }
  }
}

// An independent FK: rotation matrices built from the raw channel values
// (degrees, R = Rz Ry Rx) and chained by hand, without the library's
// quaternions, compared with the library's FK on every 10th frame.
TEST(Bvh, ForwardKinematicsMatchesIndependentMatrixComputation) {
  const std::string text = ReadText(DataPath("cmu_10_01_soccer_kick.bvh"));
  const Motion m = ParseBvh(text, "kick");
  const Skeleton& s = m.skeleton();
  const auto rows = RawRows(text);
  const double u = kCmuUnitMetres, d2r = kPi / 180.0;
  auto rz = [](double t) { return Mat3(Vec3(cos(t), sin(t), 0), Vec3(-sin(t), cos(t), 0), Vec3(0, 0, 1)); };
  auto ry = [](double t) { return Mat3(Vec3(cos(t), 0, -sin(t)), Vec3(0, 1, 0), Vec3(sin(t), 0, cos(t))); };
  auto rx = [](double t) { return Mat3(Vec3(1, 0, 0), Vec3(0, cos(t), sin(t)), Vec3(0, -sin(t), cos(t))); };
  FkWorkspace ws(s);
  double worst = 0.0;
  for (size_t f = 0; f < rows.size(); f += 10) {
    const auto& r = rows[f];
    std::vector<Mat3> g(s.num_joints());
    std::vector<Vec3> p(s.num_points());
    for (int j = 0; j < s.num_joints(); ++j) {
      const int c = j == 0 ? 3 : 3 + 3 * j;  // root: 3 positions first
      const Mat3 local = rz(r[c] * d2r) * ry(r[c + 1] * d2r) * rx(r[c + 2] * d2r);
      if (j == 0) {
        g[0] = local;
        p[0] = u * Vec3(r[0], r[1], r[2]);
      } else {
        g[j] = g[s.parent(j)] * local;
        p[j] = p[s.parent(j)] + g[s.parent(j)] * s.offset(j);
      }
    }
    for (int e = 0; e < s.num_end_sites(); ++e) {
      const int pj = s.end_site(e).parent;
      p[s.num_joints() + e] = p[pj] + g[pj] * s.end_site(e).offset;
    }
    ForwardKinematics(s, m.root_position(f), m.frame_rotations(f), &ws);
    for (int i = 0; i < s.num_points(); ++i) worst = std::max(worst, glm::length(ws.positions[i] - p[i]));
  }
  EXPECT_LT(worst, 1e-12);
}

// ---- malformed input: an error naming the file and the line ---------------

struct Bad {
  const char* name;
  std::string text;
  int line;
  const char* says;
};

std::string Fixture() { return ReadText(FixturePath("two_joints.bvh")); }
std::string Replace(std::string s, const std::string& from, const std::string& to) {
  return s.replace(s.find(from), from.size(), to);
}

TEST(Bvh, MalformedFilesNameFileAndLine) {
  const std::string good = Fixture();
  const std::vector<Bad> cases = {
      {"truncated rows", good.substr(0, good.rfind("1 2 3")), 19, "truncated"},
      {"truncated hierarchy", good.substr(0, good.find("End Site")), 10, "truncated"},
      {"short row", Replace(good, "90 90 0 0", "90 90 0"), 20, "has 8 values"},
      {"long row", Replace(good, "90 90 0 0", "90 90 0 0 1"), 20, "has 10 values"},
      {"unknown channel", Replace(good, "Xrotation Yrotation", "Xrotation Wrotation"), 5,
       "unknown channel 'Wrotation'"},
      {"nan", Replace(good, "90 90 0 0", "90 nan 0 0"), 20, "not a finite number"},
      {"inf", Replace(good, "0 0 0 0 0 0 0 0 0", "0 0 0 0 0 0 0 inf 0"), 19, "not a finite number"},
      {"missing MOTION", good.substr(0, good.find("MOTION")), 16, "no MOTION"},
      {"bad frame count", Replace(good, "Frames: 2", "Frames: two"), 17, "frame count"},
      {"extra rows", good + "0 0 0 0 0 0 0 0 0\n", 21, "more rows"},
      {"bad frame time", Replace(good, "0.04", "-0.04"), 18, "Frame Time"},
      // (Row 19 holds the Arm's OFFSET z, 0, in the new position channel; row 20 moves it.)
      {"a joint's position moving", Replace(good, "CHANNELS 3 Zrotation", "CHANNELS 3 Zposition"), 20,
       "other than the root"},
      {"not BVH", "hello", 1, "HIERARCHY"},
      // A bone longer than a person is tall: an OFFSET typo (the file reads in metres).
      {"a bone of 100 m", Replace(good, "OFFSET 1 0 0", "OFFSET 100 0 0"), 8, "joint 'Arm' is 100 m long"},
      {"an End Site of 30 m", Replace(good, "OFFSET 0 2 0", "OFFSET 30 2 0"), 12, "End Site of 'Arm'"},
  };
  for (const Bad& c : cases) {
    try {
      ParseBvh(c.text, "broken.bvh");
      ADD_FAILURE() << c.name << ": no error";
    } catch (const FileFormatError& e) {
      EXPECT_EQ(e.path(), "broken.bvh") << c.name;
      EXPECT_EQ(e.line(), c.line) << c.name << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find(c.says), std::string::npos) << c.name << ": " << e.what();
      EXPECT_EQ(std::string(e.what()).rfind("broken.bvh:" + std::to_string(c.line) + ": ", 0), 0u)
          << e.what();
    }
  }
}

TEST(Bvh, MissingFileIsAFileFormatError) {
  try {
    ReadBvh("/nonexistent/clip.bvh");
    FAIL();
  } catch (const FileFormatError& e) {
    EXPECT_EQ(e.line(), 0);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/clip.bvh"), std::string::npos);
  }
}

TEST(Bvh, UnknownUnitAsksForAScale) {
  const std::string tall = Replace(Fixture(), "OFFSET 0 2 0", "OFFSET 0 20 0");  // 20 units
  EXPECT_THROW(ParseBvh(tall, "tall.bvh"), FileFormatError);
  EXPECT_NO_THROW(ParseBvh(tall, "tall.bvh", 0.1));
  const std::string cm = Replace(Fixture(), "OFFSET 0 2 0", "OFFSET 0 170 0");
  EXPECT_DOUBLE_EQ(ParseBvh(cm, "cm.bvh").skeleton().file_unit(), 0.01);
}

TEST(Bvh, WriteFailureLeavesNoFile) {
  const Motion m = ReadBvh(FixturePath("two_joints.bvh"));
  EXPECT_THROW(WriteBvh(m, "/nonexistent-folder/out.bvh"), FileFormatError);
  // A motion whose rotation does not fit the joint's channels is rejected
  // before the file is touched.
  std::vector<JointSpec> joints = m.skeleton().joints();
  joints[1].channels = {Channel::kZrotation};
  auto one = std::make_shared<const Skeleton>(joints, m.skeleton().end_sites());
  const Motion bad(one, 0.04, m.root_positions(), m.rotations());
  const std::string path = TmpPath("must_not_exist.bvh");
  std::remove(path.c_str());
  EXPECT_NO_THROW(
      WriteBvh(Motion(one, 0.04, {m.root_position(0)}, {m.rotation(0, 0), m.rotation(0, 1)}), path));
  std::remove(path.c_str());
  std::vector<Quat> rots = m.rotations();
  rots[3] = QuatExp(Vec3(0.3, 0.0, 0.0));  // frame 1, Arm: about x, but Arm only has Zrotation
  EXPECT_THROW(WriteBvh(Motion(one, 0.04, m.root_positions(), rots), path), InvalidArgument);
  EXPECT_FALSE(std::ifstream(path).good());
}

TEST(Bvh, OtherChannelOrdersRoundTrip) {
  const Motion m = ReadBvh(FixturePath("two_joints.bvh"));
  const Motion back = ParseBvh(FormatBvh(m), "again");
  for (int f = 0; f < m.num_frames(); ++f) {
    for (int j = 0; j < m.num_joints(); ++j) {
      EXPECT_LT(testing::RotationDistance(back.rotation(f, j), m.rotation(f, j)), 1e-9);
    }
  }
  EXPECT_NE(FormatBvh(m).find("CHANNELS 3 Zrotation Xrotation Yrotation"), std::string::npos);
  EXPECT_NE(FormatBvh(m).find("1.000000 2.000000 3.000000 0.000000 0.000000 90.000000 90.000000"),
            std::string::npos);
}

}  // namespace
}  // namespace motionrecon

namespace motionrecon {
namespace {

// The three Euler rules on a root that turns past 180 deg.
TEST(Bvh, EulerBranchRules) {
  const Motion m = ReadBvh(testing::DataPath("cmu_01_01_forward_jumps.bvh"));
  auto max_abs_root_channel = [](const std::string& text) {
    double worst = 0.0;
    for (const auto& row : testing::RawRows(text)) {
      for (int c = 3; c < 6; ++c) worst = std::max(worst, std::abs(row[c]));
    }
    return worst;
  };
  auto max_jump = [](const std::string& text, int column) {
    const auto rows = testing::RawRows(text);
    double worst = 0.0;
    for (size_t f = 2; f < rows.size(); ++f)
      worst = std::max(worst, std::abs(rows[f][column] - rows[f - 1][column]));
    return worst;
  };
  const std::string principal = FormatBvh(m, 4, EulerBranch::kPrincipal);
  const std::string continuous = FormatBvh(m, 4, EulerBranch::kContinuous);
  EXPECT_LE(max_abs_root_channel(principal), 180.0 + 1e-4);
  EXPECT_GT(max_abs_root_channel(continuous), 190.0);  // the turn keeps going
  EXPECT_GT(max_jump(principal, 3), 90.0);             // a flip where the heading wraps
  // Near gimbal lock (heading through +-90 deg) the clip's own Z channel
  // jumps 44 deg in a frame; the continuous rule adds no jump of its own.
  const std::string original = testing::ReadText(testing::DataPath("cmu_01_01_forward_jumps.bvh"));
  EXPECT_LE(max_jump(continuous, 3), max_jump(original, 3) + 1e-3);
  // All three describe the same rotations.
  for (const std::string* text : {&principal, &continuous}) {
    const Motion back = ParseBvh(*text, "rules");
    for (int f = 0; f < m.num_frames(); f += 50) {
      EXPECT_LT(AngleBetween(back.rotation(f, 0), m.rotation(f, 0)), 1e-5);
    }
  }
}

}  // namespace
}  // namespace motionrecon

namespace motionrecon {
namespace {

std::string Hierarchy(const std::string& joint_body, const std::string& rows,
                      const std::string& frames = "1") {
  return "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation "
         "Yrotation Xrotation\n" +
         joint_body + "}\nMOTION\nFrames: " + frames + "\nFrame Time: 0.01\n" + rows;
}
const char* kLeg =
    "  JOINT Leg\n  {\n    OFFSET 0 -1 0\n    CHANNELS 2 Xrotation Yrotation\n    End Site\n    {\n      "
    "OFFSET 0 -1 0\n    }\n  }\n";

TEST(Bvh, RejectsStructuralMistakes) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"second OFFSET", Hierarchy("  OFFSET 0 0 0\n", "0 0 0 0 0 0\n")},
      {"second CHANNELS", Hierarchy("  CHANNELS 0\n", "0 0 0 0 0 0\n")},
      {"come after its children",
       Hierarchy("  JOINT Leg\n  {\n    OFFSET 0 -1 0\n    JOINT Foot\n    {\n      OFFSET 0 -1 0\n    }\n"
                 "    CHANNELS 1 Xrotation\n  }\n",
                 "0 0 0 0 0 0 0\n")},
      {"after the frame time", Replace(Hierarchy(kLeg, "0 0 0 0 0 0 0 0\n"), "0.01\n", "0.01 garbage\n")},
      {"between 1e-9 and 1e6", Replace(Hierarchy(kLeg, "0 0 0 0 0 0 0 0\n"), "0.01\n", "1e-320\n")},
      {"not a finite number", Hierarchy(kLeg, "0 0 0 0 0 0 +-1 0\n")},
      {"count from 0 to 6",
       Replace(Hierarchy(kLeg, "0 0 0 0 0 0\n"), "CHANNELS 2 Xrotation Yrotation", "CHANNELS -0")},
      {"must be UTF-8 text", Replace(Hierarchy(kLeg, "0 0 0 0 0 0 0 0\n"), "JOINT Leg", "JOINT L\xe9g")},
      {"overlong or invalid", Replace(Hierarchy(kLeg, "0 0 0 0 0 0 0 0\n"), "JOINT Leg", "JOINT L\xc0\x80g")},
      {"overlong or invalid",
       Replace(Hierarchy(kLeg, "0 0 0 0 0 0 0 0\n"), "JOINT Leg", "JOINT L\xed\xa0\x80g")},
      {"starts no character", Replace(Hierarchy(kLeg, "0 0 0 0 0 0 0 0\n"), "JOINT Leg", "JOINT L\xf8g")},
      {"control characters", Replace(Hierarchy(kLeg, "0 0 0 0 0 0 0 0\n"), "JOINT Leg", "JOINT L\x01g")},
      {"at most 1e7 file units",
       Replace(Hierarchy(kLeg, "0 0 0 0 0 0 0 0\n"), "OFFSET 0 -1 0", "OFFSET 0 -1e8 0")},
  };
  for (const auto& [says, text] : cases) {
    try {
      ParseBvh(text, "bad.bvh", 1.0);
      ADD_FAILURE() << says << ": accepted";
    } catch (const FileFormatError& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << says << ": " << e.what();
    }
  }
}

TEST(Bvh, NonRootPositionChannelsHoldingTheOffsetAreDropped) {
  // Bandai-Namco's files give every joint position channels that repeat its OFFSET.
  const std::string held =
      "  JOINT Leg\n  {\n    OFFSET 0.5 -40 2\n    CHANNELS 6 Xposition Yposition Zposition Zrotation "
      "Xrotation Yrotation\n    End Site\n    {\n      OFFSET 0 -40 0\n    }\n  }\n";
  const std::string plain =
      "  JOINT Leg\n  {\n    OFFSET 0.5 -40 2\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site\n"
      "    {\n      OFFSET 0 -40 0\n    }\n  }\n";
  const Motion a = ParseBvh(Hierarchy(held,
                                      "1 90 3 10 20 30 0.5 -40 2 15 -25 35\n0 90 0 0 0 0 0.50000001 -40 2 "
                                      "40 50 60\n",
                                      "2"),
                            "held.bvh", 0.01);
  const Motion b = ParseBvh(Hierarchy(plain, "1 90 3 10 20 30 15 -25 35\n0 90 0 0 0 0 40 50 60\n", "2"),
                            "plain.bvh", 0.01);
  ASSERT_EQ(a.num_joints(), b.num_joints());
  EXPECT_EQ(a.skeleton().joint(1).channels, b.skeleton().joint(1).channels);
  for (int f = 0; f < 2; ++f) {
    EXPECT_NEAR(glm::length(a.root_position(f) - b.root_position(f)), 0.0, 1e-15);
    for (int j = 0; j < 2; ++j)
      EXPECT_LT(testing::RotationDistance(a.rotation(f, j), b.rotation(f, j)), 1e-15);
  }
  // A joint that really moves is an error naming the frame, the joint and the fix.
  try {
    ParseBvh(Hierarchy(held, "1 90 3 10 20 30 0.5 -40 2 15 -25 35\n0 90 0 0 0 0 0.5 -38 2 40 50 60\n", "2"),
             "moving.bvh", 0.01);
    ADD_FAILURE() << "accepted";
  } catch (const FileFormatError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("moving.bvh:"), std::string::npos) << what;
    EXPECT_NE(what.find("frame 1: joint 'Leg' Yposition"), std::string::npos) << what;
    EXPECT_NE(what.find("other than the root"), std::string::npos) << what;
  }
}

TEST(Bvh, ZUpFilesAreTurnedYUpAndWrittenBackZUp) {
  // The walk written as a Z-up file would be: the writer turns a skeleton marked Z-up back.
  const Motion walk = ReadBvh(DataPath("cmu_10_04_walk.bvh")).Slice(0, 40);
  const Motion marked(std::make_shared<const Skeleton>(walk.skeleton().WithFileZUp(true)), walk.frame_time(),
                      walk.root_positions(), walk.rotations());
  const std::string z_up = FormatBvh(marked, 6);
  ASSERT_NE(z_up, FormatBvh(walk, 6));
  const Motion read = ParseBvh(z_up, "z_up.bvh");
  EXPECT_TRUE(read.skeleton().file_z_up());
  EXPECT_FALSE(walk.skeleton().file_z_up());
  EXPECT_DOUBLE_EQ(read.skeleton().file_unit(), walk.skeleton().file_unit());
  // Read back, it stands as the Y-up file does: the same points, to print precision.
  std::vector<double> a(static_cast<size_t>(walk.num_frames()) * walk.skeleton().num_points() * 3),
      b(a.size());
  ForwardKinematicsMotion(walk, a.data());
  ForwardKinematicsMotion(read, b.data());
  double largest = 0.0;
  for (size_t i = 0; i < a.size(); ++i) largest = std::max(largest, std::abs(a[i] - b[i]));
  EXPECT_LT(largest, 1e-5);
  // And it is written back Z-up, as it came: the same hierarchy, the same values to print
  // precision (the angles pass through a rotation and back).
  const std::string again = FormatBvh(read, 6);
  EXPECT_EQ(again.substr(0, again.find("MOTION")), z_up.substr(0, z_up.find("MOTION")));
  const auto x = RawRows(again), y = RawRows(z_up);
  ASSERT_EQ(x.size(), y.size());
  double worst = 0.0;
  for (size_t f = 0; f < x.size(); ++f) {
    ASSERT_EQ(x[f].size(), y[f].size());
    for (size_t i = 0; i < x[f].size(); ++i) worst = std::max(worst, std::abs(x[f][i] - y[f][i]));
  }
  EXPECT_LT(worst, 2e-6);
}

TEST(Bvh, AGivenUpAxisOverridesTheDetection) {
  const Motion walk = ReadBvh(DataPath("cmu_10_04_walk.bvh")).Slice(0, 5);
  const std::string y_up = FormatBvh(walk, 6);
  // Read as Z-up although it stands along y: turned, so it lies along -z, and marked.
  const double unit = walk.skeleton().file_unit();  // (lying down it has no height to infer it from)
  const Motion forced = ParseBvh(y_up, "walk.bvh", unit, UpAxis::kZ);
  EXPECT_TRUE(forced.skeleton().file_z_up());
  const auto rest = forced.skeleton().RestPositions(), plain = walk.skeleton().RestPositions();
  const int head = walk.skeleton().PointIndex("Head_End");
  EXPECT_NEAR(rest[head].z, -plain[head].y, 1e-9);
  EXPECT_NEAR(rest[head].y, plain[head].z, 1e-9);
  // And a Z-up file read as Y-up is left as it lies.
  const Motion marked(std::make_shared<const Skeleton>(walk.skeleton().WithFileZUp(true)), walk.frame_time(),
                      walk.root_positions(), walk.rotations());
  const Motion lying = ParseBvh(FormatBvh(marked, 6), "z_up.bvh", unit, UpAxis::kY);
  EXPECT_FALSE(lying.skeleton().file_z_up());
  EXPECT_TRUE(ParseBvh(FormatBvh(marked, 6), "z_up.bvh").skeleton().file_z_up());
}

TEST(Bvh, DeepHierarchyIsAnErrorNotACrash) {
  std::string body;
  for (int i = 0; i < 20000; ++i) body += "JOINT j" + std::to_string(i) + " { OFFSET 0 0.0001 0 CHANNELS 0\n";
  EXPECT_THROW(ParseBvh(Hierarchy(body, "0 0 0 0 0 0\n"), "deep.bvh", 1.0), FileFormatError);
}

TEST(Bvh, HugeFrameCountWithFewRowsIsTruncatedNotAnAllocation) {
  try {
    ParseBvh(Hierarchy(kLeg, "0 0 0 0 0 0 0 0\n", "2000000"), "short.bvh", 1.0);
    FAIL();
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("ends after 1 of 2000000"), std::string::npos) << e.what();
  }
  try {  // beyond what a clip may hold: refused before any row is read
    ParseBvh(Hierarchy(kLeg, "0 0 0 0 0 0 0 0\n", "2000000000"), "long.bvh", 1.0);
    FAIL();
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("more than a clip may hold (20000000 joint rotations)"),
              std::string::npos)
        << e.what();
  }
}

// The fuzzer's 116-byte file: no channels anywhere and 'Frames: 1000000000' allocated 2.6 GB.
TEST(Bvh, NoChannelsAndAHugeFrameCountIsAnErrorNotAnAllocation) {
  const std::string text =
      "HIERARCHY\nROOT A\n{\n OFFSET 0 1 0\n CHANNELS 0\n End Site\n {\n OFFSET 0 1 0\n }\n}\n"
      "MOTION\nFrames: 1000000000\nFrame Time: 0.5\n\n";
  try {
    ParseBvh(text, "empty.bvh", 1.0);
    FAIL();
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("more than a clip may hold"), std::string::npos) << e.what();
  }
  try {
    ParseBvh(Replace(text, "1000000000", "1000"), "empty.bvh", 1.0);
    FAIL();
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("no channels and 1 lines follow"), std::string::npos) << e.what();
  }
}

// 100k End Sites took 60 s (each named by counting its siblings again); now a limit, and
// the count kept per joint.
TEST(Bvh, TooManyJointsOrEndSitesAreNamedLimits) {
  std::string sites;
  for (int i = 0; i < kMaxSkeletonJoints + 1; ++i) sites += "End Site { OFFSET 0 1 0 }\n";
  try {
    ParseBvh(Hierarchy(sites, "0 0 0 0 0 0\n"), "sites.bvh", 1.0);
    FAIL();
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("more than 10000 End Sites"), std::string::npos) << e.what();
  }
  std::string joints;
  for (int i = 0; i < kMaxSkeletonJoints + 1; ++i)
    joints += "JOINT j" + std::to_string(i) + " { OFFSET 0 1 0 }\n";
  try {
    ParseBvh(Hierarchy(joints, "0 0 0 0 0 0\n"), "joints.bvh", 1.0);
    FAIL();
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("more than 10000 joints"), std::string::npos) << e.what();
  }
  const Motion m = ParseBvh(Hierarchy(Replace(sites, "End Site { OFFSET 0 1 0 }\n", ""), "0 0 0 0 0 0\n"),
                            "none.bvh", 1.0);  // (the Replace removes the first only)
  EXPECT_EQ(m.skeleton().num_end_sites(), kMaxSkeletonJoints);
  EXPECT_EQ(m.skeleton().end_site(kMaxSkeletonJoints - 1).name,
            "Hips_End" + std::to_string(kMaxSkeletonJoints));
}

TEST(Skeleton, NamesMustBeUtf8WithoutControlCharacters) {
  for (const std::string bad :
       {std::string("a\0b", 3), std::string("tab\there"), std::string("\xff"), std::string(300, 'x')}) {
    try {
      Skeleton({{bad, -1, Vec3(0.0), {}}}, {});
      ADD_FAILURE() << "accepted";
    } catch (const InvalidArgument& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("joint 0"), std::string::npos) << what;
      for (unsigned char c : what) EXPECT_TRUE(c >= 32 && c < 127) << what;  // the message itself is clean
    }
  }
  EXPECT_NO_THROW(Skeleton({{"Hüfte", -1, Vec3(0.0), {}}}, {}));
}

TEST(Bvh, TwoChannelJointsRoundTripOnBothBranches) {
  for (const char* row : {"0 0 0 0 0 0 179 100\n", "0 0 0 0 0 0 -170 -120\n", "0 0 0 0 0 0 30 -45\n"}) {
    const Motion m = ParseBvh(Hierarchy(kLeg, row), "two.bvh", 1.0);
    std::string text;
    ASSERT_NO_THROW(text = FormatBvh(m)) << row;
    const Motion back = ParseBvh(text, "again.bvh", 1.0);
    EXPECT_LT(AngleBetween(back.rotation(0, 1), m.rotation(0, 1)), 1e-9) << row;
  }
}

TEST(Bvh, RootMotionWithoutAChannelIsAnError) {
  const std::string text =
      Replace(Hierarchy("", "2\n"), "CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation",
              "CHANNELS 1 Yposition");
  const Motion m = ParseBvh(text, "y.bvh", 1.0);
  EXPECT_EQ(m.root_position(0), Vec3(0, 2, 0));
  const Motion moved(m.skeleton_ptr(), 0.01, {Vec3(5, 2, -3)}, {IdentityQuat()});
  EXPECT_THROW(FormatBvh(moved), InvalidArgument);
  EXPECT_NO_THROW(FormatBvh(m));
}

TEST(Bvh, FileWithoutChannelsRoundTrips) {
  const std::string text =
      "HIERARCHY\nROOT A\n{\n  OFFSET 0 1 0\n  CHANNELS 0\n  End Site\n  {\n    OFFSET 0 1 0\n  "
      "}\n}\nMOTION\nFrames: 3\nFrame Time: 0.5\n\n\n\n";
  const Motion m = ParseBvh(text, "still.bvh", 1.0);
  ASSERT_EQ(m.num_frames(), 3);
  const Motion back = ParseBvh(FormatBvh(m), "again.bvh", 1.0);
  EXPECT_EQ(back.num_frames(), 3);
  EXPECT_EQ(back.root_position(2), Vec3(0, 1, 0));
}

TEST(Bvh, OldMacLineEndings) {
  std::string text = testing::ReadText(testing::FixturePath("two_joints.bvh"));
  std::replace(text.begin(), text.end(), '\n', '\r');
  const Motion m = ParseBvh(text, "mac.bvh");
  EXPECT_EQ(m.num_frames(), 2);
}

// Huge values are written in full (no garbage from a short buffer), and a
// position that overflows once scaled to metres is a file error.
TEST(Bvh, HugeValuesAreWrittenInFullAndOverflowIsAnError) {
  const Motion m = ReadBvh(testing::FixturePath("two_joints.bvh"));
  const Motion far(m.skeleton_ptr(), 0.04, {Vec3(1e300, 0, 0)}, {m.rotation(0, 0), m.rotation(0, 1)});
  EXPECT_NO_THROW(FormatBvh(far));  // 1e300 has 301 digits: still written exactly
  const std::string text = FormatBvh(far);
  EXPECT_EQ(text.find('\0'), std::string::npos);
  const std::string big =
      Replace(testing::ReadText(testing::FixturePath("two_joints.bvh")), "1 2 3", "1e308 2 3");
  try {  // the fuzzer's 1e307 m roots: no motion capture is that far out
    ParseBvh(big, "big.bvh", 1.0);
    FAIL();
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("of at most 1e7"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(ParseBvh(Replace(big, "1e308", "9e6"), "big.bvh", 1.0));
}

}  // namespace
}  // namespace motionrecon
