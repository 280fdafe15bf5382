#include "motionrecon/skeleton.h"

#include <gtest/gtest.h>

#include <cmath>
#include <unordered_map>

#include "motionrecon/bvh.h"
#include "motionrecon/status.h"
#include "test_util.h"

namespace motionrecon {
namespace {

using C = Channel;

std::vector<JointSpec> Chain() {
  return {{"root",
           -1,
           Vec3(0.0),
           {C::kXposition, C::kYposition, C::kZposition, C::kZrotation, C::kYrotation, C::kXrotation}},
          {"a", 0, Vec3(0, 1, 0), {C::kZrotation, C::kXrotation}},
          {"b", 1, Vec3(0, 1, 0), {}}};
}

TEST(Skeleton, BuildsAndNamesPoints) {
  const Skeleton s(Chain(), {{"b_End", 2, Vec3(0, 0.5, 0)}});
  EXPECT_EQ(s.num_joints(), 3);
  EXPECT_EQ(s.num_points(), 4);
  EXPECT_EQ(s.point_name(3), "b_End");
  EXPECT_EQ(s.point_joint(3), 2);
  EXPECT_EQ(s.FindPoint("b_End"), 3);
  EXPECT_EQ(s.FindJoint("b_End"), -1);
  const auto rest = s.RestPositions();
  EXPECT_EQ(rest[3], Vec3(0, 2.5, 0));
}

TEST(Skeleton, RejectsInvalidJoints) {
  auto j = Chain();
  j[2].parent = 2;
  EXPECT_THROW(Skeleton(j, {}), InvalidArgument);
  j = Chain();
  j[2].name = "a";
  EXPECT_THROW(Skeleton(j, {}), InvalidArgument);
  j = Chain();
  j[1].channels.push_back(C::kXposition);
  EXPECT_THROW(Skeleton(j, {}), InvalidArgument);
  j = Chain();
  j[1].offset.x = NAN;
  EXPECT_THROW(Skeleton(j, {}), InvalidArgument);
  EXPECT_THROW(Skeleton({}, {}), InvalidArgument);
  EXPECT_THROW(Skeleton(Chain(), {{"x", 7, Vec3(0.0)}}), InvalidArgument);
  try {
    Skeleton(Chain(), {}).JointIndex("nope");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("root, a, b"), std::string::npos) << e.what();
  }
}

TEST(Skeleton, DefaultDofMapOfGenericSkeleton) {
  const Skeleton s(Chain(), {});
  const DofMap& m = s.dof_map();
  EXPECT_TRUE(m.root_translation());
  EXPECT_EQ(m.joint_dofs(0), 3);
  EXPECT_EQ(m.joint_dofs(1), 3);  // has rotation channels
  EXPECT_EQ(m.joint_dofs(2), 0);  // no channels: fixed
  EXPECT_EQ(m.num_dofs(), 9);
  EXPECT_EQ(m.joint_offset(1), 6);
  EXPECT_TRUE(s.segment_masses().empty());
}

TEST(DofMap, ValidatesAxes) {
  EXPECT_THROW(DofMap(false, {{Vec3(0.0)}}), InvalidArgument);
  EXPECT_THROW(DofMap(false, {{Vec3(1, 0, 0), Vec3(2, 0, 0)}}), InvalidArgument);
  EXPECT_THROW(DofMap(false, {{Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0)}}), InvalidArgument);
  EXPECT_THROW(DofMap(false, {{Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(1, 1, 1)}}),
               InvalidArgument);
  const DofMap m(false, {{}, {Vec3(0, 3, 0)}});
  EXPECT_EQ(m.axes(1)[0], Vec3(0, 1, 0));  // normalised
  EXPECT_EQ(m.num_dofs(), 1);
  EXPECT_EQ(m.joint_offset(1), 0);
  const Skeleton s(Chain(), {});
  EXPECT_THROW(s.WithDofMap(m), InvalidArgument);  // 2 joints vs 3
  const Skeleton t = s.WithDofMap(DofMap(false, {{}, {Vec3(1, 0, 0)}, {}}));
  EXPECT_EQ(t.dof_map().num_dofs(), 1);
  EXPECT_EQ(s.dof_map().num_dofs(), 9);  // the original is unchanged
}

class CmuSkeleton : public ::testing::Test {
 protected:
  void SetUp() override {
    motion_ = std::make_unique<Motion>(ReadBvh(testing::DataPath("cmu_10_04_walk.bvh")));
  }
  const Skeleton& skel() const { return motion_->skeleton(); }
  std::unique_ptr<Motion> motion_;
};

TEST_F(CmuSkeleton, Has40DofMapOfThePaper) {
  EXPECT_TRUE(IsCmuSkeleton(skel()));
  EXPECT_EQ(skel().num_joints(), 31);
  EXPECT_EQ(skel().num_end_sites(), 7);
  const DofMap& m = skel().dof_map();
  EXPECT_EQ(m.num_dofs(), 40);
  EXPECT_TRUE(m.root_translation());
  EXPECT_EQ(m.joint_dofs(skel().JointIndex("Hips")), 3);
  EXPECT_EQ(m.joint_dofs(skel().JointIndex("LowerBack")), 3);
  EXPECT_EQ(m.joint_dofs(skel().JointIndex("Neck")), 3);
  for (const char* hinge : {"LeftLeg", "RightLeg", "LeftForeArm", "RightForeArm"}) {
    EXPECT_EQ(m.joint_dofs(skel().JointIndex(hinge)), 1) << hinge;
  }
  EXPECT_EQ(m.joint_dofs(skel().JointIndex("Spine")), 0);
  EXPECT_EQ(m.joint_dofs(skel().JointIndex("LeftToeBase")), 0);
}

// The knee and elbow axes are the axes the mocap actually rotates about: the
// rotation of every hinge joint on every shipped clip is a rotation about the
// map's axis (to print precision), with positive angles (flexion).
TEST_F(CmuSkeleton, HingeAxesMatchEveryShippedClip) {
  for (const auto& clip : testing::ShippedClips()) {
    const Motion m = ReadBvh(testing::DataPath(clip));
    for (const char* hinge : {"LeftLeg", "RightLeg", "LeftForeArm", "RightForeArm"}) {
      const int j = m.skeleton().JointIndex(hinge);
      const Vec3 axis = m.skeleton().dof_map().axes(j)[0];
      double min_angle = 1e9, max_off_axis = 0.0;
      for (int f = 1; f < m.num_frames(); ++f) {
        const Vec3 v = QuatLog(m.rotation(f, j));
        const double along = glm::dot(v, axis);
        min_angle = std::min(min_angle, along);
        max_off_axis = std::max(max_off_axis, glm::length(v - along * axis));
      }
      EXPECT_LT(max_off_axis, 1e-5) << clip << " " << hinge;  // 4-decimal degrees
      EXPECT_GT(min_angle, -1e-3) << clip << " " << hinge;
    }
  }
}

TEST_F(CmuSkeleton, HingeAxesArePerpendicularToTheirBones) {
  const Skeleton& s = skel();
  for (auto [joint, child] : {std::pair{"LeftLeg", "LeftFoot"},
                              {"RightLeg", "RightFoot"},
                              {"LeftForeArm", "LeftHand"},
                              {"RightForeArm", "RightHand"}}) {
    const Vec3 axis = s.dof_map().axes(s.JointIndex(joint))[0];
    const Vec3 bone = glm::normalize(s.offset(s.JointIndex(child)));
    EXPECT_NEAR(glm::dot(axis, bone), 0.0, 1e-3) << joint;
  }
}

TEST_F(CmuSkeleton, SegmentMassesSumToOneAndSitInsideTheBody) {
  const auto& masses = skel().segment_masses();
  ASSERT_EQ(masses.size(), 14u);
  double total = 0.0;
  Vec3 com(0.0);
  const auto rest = skel().RestPositions();
  for (const auto& m : masses) {
    total += m.fraction;
    com += m.fraction * (rest[m.joint] + m.local_com);
  }
  EXPECT_NEAR(total, 1.0, 1e-9);
  // Standing rest pose: the centre of mass is near the hips, above the knees
  // and below the neck, and on the body's midline.
  const double hips = rest[skel().JointIndex("Hips")].y;
  EXPECT_LT(std::abs(com.y - hips), 0.15);
  EXPECT_GT(com.y, rest[skel().JointIndex("LeftLeg")].y);
  EXPECT_LT(com.y, rest[skel().JointIndex("Neck")].y);
  EXPECT_LT(std::abs(com.x), 0.05);
}

TEST_F(CmuSkeleton, SegmentMassesOfARenamedRigFollowTheGivenNames) {
  // The same bones under other names: de Leva's table through a name map gives the same masses.
  std::vector<JointSpec> joints = skel().joints();
  std::vector<EndSite> ends = skel().end_sites();
  std::unordered_map<std::string, std::string> names;
  for (auto& j : joints) names[j.name] = "rig:" + j.name, j.name = "rig:" + j.name;
  for (auto& e : ends) names[e.name] = "rig:" + e.name, e.name = "rig:" + e.name;
  const Skeleton rig(joints, ends);
  EXPECT_TRUE(rig.segment_masses().empty());  // not CMU by name
  const auto masses = DeLevaSegmentMasses(rig, names);
  const auto& cmu = skel().segment_masses();
  ASSERT_EQ(masses.size(), cmu.size());
  for (size_t i = 0; i < masses.size(); ++i) {
    EXPECT_EQ(masses[i].name, cmu[i].name);
    EXPECT_EQ(masses[i].joint, cmu[i].joint);
    EXPECT_EQ(masses[i].fraction, cmu[i].fraction);
    EXPECT_LT(glm::length(masses[i].local_com - cmu[i].local_com), 1e-12);
  }
  // An identity map on the CMU skeleton is the default table.
  EXPECT_EQ(DeLevaSegmentMasses(skel(), {}).size(), cmu.size());
  // A point the rig lacks is named, with the CMU name it stands for.
  names["Head_End"] = "rig:Nope";
  try {
    DeLevaSegmentMasses(rig, names);
    ADD_FAILURE() << "expected InvalidArgument";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("'rig:Nope'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'Head_End'"), std::string::npos) << e.what();
  }
}

TEST_F(CmuSkeleton, ScaledAndNewOffsetsGiveNewSkeletons) {
  const Skeleton& s = skel();
  const Skeleton big = s.Scaled(2.0);
  EXPECT_EQ(big.offset(3), 2.0 * s.offset(3));
  EXPECT_EQ(big.end_site(0).offset, 2.0 * s.end_site(0).offset);
  EXPECT_EQ(big.segment_masses()[3].local_com, 2.0 * s.segment_masses()[3].local_com);
  EXPECT_TRUE(big.SameTopology(s));
  EXPECT_THROW(s.Scaled(0.0), InvalidArgument);
  std::vector<Vec3> jo, eo;
  for (const auto& j : s.joints()) jo.push_back(1.1 * j.offset);
  for (const auto& e : s.end_sites()) eo.push_back(1.1 * e.offset);
  const Skeleton actor = s.WithOffsets(jo, eo);
  EXPECT_EQ(actor.offset(5), jo[5]);
  EXPECT_NEAR(glm::length(actor.segment_masses()[8].local_com - 1.1 * s.segment_masses()[8].local_com), 0.0,
              1e-12);
  EXPECT_EQ(actor.dof_map().num_dofs(), 40);
  jo.pop_back();
  EXPECT_THROW(s.WithOffsets(jo, eo), InvalidArgument);
  EXPECT_FALSE(Skeleton(Chain(), {}).SameTopology(s));
}

TEST_F(CmuSkeleton, RestHeightIsAnAdultsInMetres) {
  const auto rest = skel().RestPositions();
  double lo = 1e9, hi = -1e9;
  for (const auto& p : rest) lo = std::min(lo, p.y), hi = std::max(hi, p.y);
  EXPECT_GT(hi - lo, 1.3);  // subject 10; the conversion drops the thorax length
  EXPECT_LT(hi - lo, 2.0);
  EXPECT_DOUBLE_EQ(skel().file_unit(), kCmuUnitMetres);
}

}  // namespace
}  // namespace motionrecon
