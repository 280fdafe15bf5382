// The articulated skeleton: joints, rest offsets, BVH channels, End Sites,
// the rotational degrees of freedom (DOF map) and segment masses.
//
// A Skeleton is immutable once built and is shared read-only between threads
// (typically through std::shared_ptr<const Skeleton>). Every "With..." or
// "Scaled..." method returns a new skeleton. Results and scratch buffers of
// the algorithms live in separate workspaces (see forward_kinematics.h).
//
// Frames and units: offsets are in metres, expressed in the parent joint's
// local frame (as in BVH). Joint 0 is the root. Joints are ordered so that
// every parent precedes its children (BVH file order has this property).
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "motionrecon/dof_map.h"
#include "motionrecon/rotation.h"

namespace motionrecon {

// One BVH channel. Rotation channels are in degrees on disk, radians inside.
enum class Channel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

// "Xposition", ..., "Zrotation".
const char* ChannelName(Channel c);
// Inverse of ChannelName; returns false for an unknown name.
bool ParseChannelName(const std::string& name, Channel* out);
inline bool IsRotation(Channel c) { return c >= Channel::kXrotation; }
// 0, 1, 2 for the x, y, z channel of either kind.
inline int ChannelAxis(Channel c) { return static_cast<int>(c) % 3; }

struct JointSpec {
  std::string name;
  int parent = -1;                // -1 for the root (joint 0) only.
  Vec3 offset{0.0};               // metres, in the parent's frame.
  std::vector<Channel> channels;  // BVH order. Position channels only on the root.
};

// A BVH "End Site": an extra point rigidly attached to its parent joint.
// Named "<parent name>_End" by the BVH reader.
struct EndSite {
  std::string name;
  int parent = -1;
  Vec3 offset{0.0};  // metres, in the parent's frame.
};

// A body segment's mass, lumped at its centre of mass, which moves rigidly
// with `joint`'s frame. `fraction` is the share of the whole body mass.
struct SegmentMass {
  std::string name;
  int joint = -1;
  Vec3 local_com{0.0};  // metres, in `joint`'s frame.
  double fraction = 0.0;
};

class Skeleton {
 public:
  // Validates the joints (unique non-empty names, parent before child, one
  // root, finite offsets, each channel at most once, position channels on the
  // root only, at most 1000 joints deep) and throws InvalidArgument naming the joint otherwise.
  // `dof_map` defaults to DefaultDofMap(*this); masses default to
  // DeLevaSegmentMasses(*this) (empty if the joint names are not recognised).
  // `file_unit` is the number of metres per unit of the file the skeleton was
  // read from (1 if it was built in code); writers use it to restore units.
  Skeleton(std::vector<JointSpec> joints, std::vector<EndSite> end_sites, double file_unit = 1.0);
  Skeleton(const Skeleton&) = default;
  Skeleton(Skeleton&&) = default;
  // Immutable: no assignment (workspaces refer to the object they were built for).
  Skeleton& operator=(const Skeleton&) = delete;
  Skeleton& operator=(Skeleton&&) = delete;

  int num_joints() const { return static_cast<int>(joints_.size()); }
  int num_end_sites() const { return static_cast<int>(end_sites_.size()); }
  // Points are the joints (0..J-1) followed by the End Sites (J..J+E-1).
  int num_points() const { return num_joints() + num_end_sites(); }

  const JointSpec& joint(int j) const { return joints_.at(j); }
  const std::vector<JointSpec>& joints() const { return joints_; }
  const EndSite& end_site(int e) const { return end_sites_.at(e); }
  const std::vector<EndSite>& end_sites() const { return end_sites_; }
  const std::string& joint_name(int j) const { return joints_.at(j).name; }
  int parent(int j) const { return joints_[j].parent; }
  const Vec3& offset(int j) const { return joints_[j].offset; }

  // Name of point p (joint or End Site).
  const std::string& point_name(int p) const;
  // The joint a point moves with: p itself for a joint, the parent for an End Site.
  int point_joint(int p) const;
  // The nearest joint whose rotation moves point p: a joint's parent (its own rotation
  // does not move its origin; -1 for the root), an End Site's joint. The joints that
  // move p are this one and its ancestors:
  //   for (int a = s.FirstMovingJoint(p); a >= 0; a = s.parent(a)) ...
  int FirstMovingJoint(int p) const { return p < num_joints() ? parent(p) : point_joint(p); }
  // Index of a joint by name, or -1.
  int FindJoint(const std::string& name) const;
  // Index of a point (joint or End Site) by name, or -1.
  int FindPoint(const std::string& name) const;
  // Like FindJoint but throws InvalidArgument listing the known names.
  int JointIndex(const std::string& name) const;
  int PointIndex(const std::string& name) const;

  // The rotational DOF basis of every joint and whether the root translates.
  const DofMap& dof_map() const { return dof_map_; }
  const std::vector<SegmentMass>& segment_masses() const { return masses_; }
  double file_unit() const { return file_unit_; }
  // Whether the file was Z-up: the BVH reader then turned it Y-up (every offset,
  // rotation and root position by -90 degrees about x), and the writer turns it back.
  bool file_z_up() const { return file_z_up_; }

  // Rest-pose (all rotations identity, root at the origin) positions of all
  // points, metres.
  std::vector<Vec3> RestPositions() const;

  // New skeletons (this one is unchanged).
  Skeleton WithDofMap(DofMap map) const;  // throws if map is for another joint count.
  Skeleton WithSegmentMasses(std::vector<SegmentMass> masses) const;
  Skeleton WithFileZUp(bool z_up) const;  // marks (only) what file_z_up() says
  // Every offset (joints, End Sites, mass centres) multiplied by `factor` > 0.
  Skeleton Scaled(double factor) const;
  // Same topology with new rest offsets (metres), e.g. an actor's proportions.
  // Mass centres are moved along their bones proportionally.
  Skeleton WithOffsets(const std::vector<Vec3>& joint_offsets,
                       const std::vector<Vec3>& end_site_offsets) const;
  // Same joint names, parents and End Sites (offsets may differ).
  bool SameTopology(const Skeleton& other) const;

 private:
  Skeleton() = default;
  void Validate() const;

  std::vector<JointSpec> joints_;
  std::vector<EndSite> end_sites_;
  std::unordered_map<std::string, int> point_index_;  // point name -> point index (names are unique)
  DofMap dof_map_;
  std::vector<SegmentMass> masses_;
  double file_unit_ = 1.0;
  bool file_z_up_ = false;
};

// Limits of a skeleton: joints and End Sites (each), and the bytes of a name.
inline constexpr int kMaxSkeletonJoints = 10000;
inline constexpr int kMaxNameBytes = 256;

// "" when `name` can name a joint or an End Site: 1 to kMaxNameBytes bytes of valid UTF-8
// (no overlong forms, no surrogates) without control characters; else what is wrong.
std::string NameProblem(const std::string& name);
// `name` for a message: printable ASCII kept, other bytes as '?', at most 40 characters.
std::string QuotedName(std::string_view name);

using SkeletonPtr = std::shared_ptr<const Skeleton>;

// The default DOF map of a skeleton: Cmu40DofMap if the joint names are
// those of the CMU (cgspeed) skeleton, otherwise root translation plus three
// rotational DOF on every joint that has rotation channels.
DofMap DefaultDofMap(const Skeleton& skeleton);

// True if the skeleton has the 31 joint names of the CMU cgspeed conversion.
bool IsCmuSkeleton(const Skeleton& skeleton);

// The paper's 40-DOF model (section 7) on the CMU skeleton: root translation
// and rotation (6), chest = LowerBack (3), neck = Neck (3), and per limb
// 3 + 1 + 3: hips LeftUpLeg/RightUpLeg, knees LeftLeg/RightLeg (hinge),
// ankles LeftFoot/RightFoot; shoulders LeftArm/RightArm, elbows
// LeftForeArm/RightForeArm (hinge), wrists LeftHand/RightHand. The hinge axes
// are the CMU ASF tibia/radius axes (knee: Rz(+-20 deg) x; elbow: Rx(-30 deg) y),
// signed so that flexion is positive. Throws InvalidArgument if the skeleton
// is not a CMU skeleton.
DofMap Cmu40DofMap(const Skeleton& skeleton);

// Segment masses of de Leva (1996, Table 4, male) mapped onto the CMU
// skeleton (docs/anthropometry.md); empty for other skeletons.
std::vector<SegmentMass> DeLevaSegmentMasses(const Skeleton& skeleton);

// The same table on any skeleton whose points `names` gives for the CMU point
// names the table uses (Head, Head_End, Neck, Spine, LeftUpLeg, RightUpLeg,
// LeftArm, LeftForeArm, LeftHand, LeftFingerBase, LeftHandIndex1, LeftLeg,
// LeftFoot, LeftToeBase_End and the Right ones); a name without an entry is
// looked up as it is. Throws InvalidArgument naming the first CMU name whose
// point (or, for a segment's body, joint) the skeleton lacks.
std::vector<SegmentMass> DeLevaSegmentMasses(const Skeleton& skeleton,
                                             const std::unordered_map<std::string, std::string>& names);

}  // namespace motionrecon
