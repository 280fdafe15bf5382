#include "motionrecon/skeleton.h"

#include <algorithm>
#include <cmath>

#include "motionrecon/status.h"

namespace motionrecon {
namespace {

const char* const kChannelNames[] = {"Xposition", "Yposition", "Zposition",
                                     "Xrotation", "Yrotation", "Zrotation"};

// Joint names of the CMU cgspeed conversion, file order. The 2008 release
// calls the finger joints LFingers / RFingers.
const char* const kCmuJoints[] = {
    "Hips",         "LHipJoint",      "LeftUpLeg",      "LeftLeg",         "LeftFoot",
    "LeftToeBase",  "RHipJoint",      "RightUpLeg",     "RightLeg",        "RightFoot",
    "RightToeBase", "LowerBack",      "Spine",          "Spine1",          "Neck",
    "Neck1",        "Head",           "LeftShoulder",   "LeftArm",         "LeftForeArm",
    "LeftHand",     "LeftFingerBase", "LeftHandIndex1", "LThumb",          "RightShoulder",
    "RightArm",     "RightForeArm",   "RightHand",      "RightFingerBase", "RightHandIndex1",
    "RThumb"};

bool SameName(const std::string& name, const char* cmu) {
  if (name == cmu) return true;
  if (std::string(cmu) == "LeftHandIndex1") return name == "LFingers";
  if (std::string(cmu) == "RightHandIndex1") return name == "RFingers";
  return false;
}

}  // namespace

const char* ChannelName(Channel c) { return kChannelNames[static_cast<int>(c)]; }

bool ParseChannelName(const std::string& name, Channel* out) {
  for (int i = 0; i < 6; ++i) {
    if (name == kChannelNames[i]) {
      *out = static_cast<Channel>(i);
      return true;
    }
  }
  return false;
}

Skeleton::Skeleton(std::vector<JointSpec> joints, std::vector<EndSite> end_sites, double file_unit)
    : joints_(std::move(joints)), end_sites_(std::move(end_sites)), file_unit_(file_unit) {
  if (joints_.size() > static_cast<size_t>(kMaxSkeletonJoints) ||
      end_sites_.size() > static_cast<size_t>(kMaxSkeletonJoints)) {
    throw InvalidArgument("Skeleton: " + std::to_string(joints_.size()) + " joints and " +
                          std::to_string(end_sites_.size()) + " End Sites; at most " +
                          std::to_string(kMaxSkeletonJoints) + " of each");
  }
  point_index_.reserve(joints_.size() + end_sites_.size());
  for (int p = 0; p < num_points(); ++p) point_index_.emplace(point_name(p), p);  // the first of a name
  Validate();
  dof_map_ = DefaultDofMap(*this);
  masses_ = DeLevaSegmentMasses(*this);
}

void Skeleton::Validate() const {
  if (joints_.empty()) throw InvalidArgument("Skeleton: no joints; give at least a root");
  if (!(file_unit_ > 0.0) || !std::isfinite(file_unit_)) {
    throw InvalidArgument("Skeleton: file_unit must be a positive number of metres");
  }
  auto finite = [](const Vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); };
  std::vector<int> depths(joints_.size(), 0);
  for (int j = 0; j < num_joints(); ++j) {
    const JointSpec& s = joints_[j];
    const std::string problem = NameProblem(s.name);
    if (!problem.empty()) {
      throw InvalidArgument("Skeleton: joint " + std::to_string(j) + " '" + QuotedName(s.name) +
                            "': " + problem);
    }
    const std::string where = "Skeleton: joint " + std::to_string(j) + " '" + s.name + "'";
    if (j == 0 && s.parent != -1) throw InvalidArgument(where + ": the root must have parent -1");
    if (j > 0 && (s.parent < 0 || s.parent >= j)) {
      throw InvalidArgument(where + " has parent " + std::to_string(s.parent) +
                            "; a parent must come before its child");
    }
    if (!finite(s.offset)) throw InvalidArgument(where + " has a non-finite offset");
    depths[j] = j == 0 ? 0 : depths[s.parent] + 1;
    if (depths[j] > 1000) throw InvalidArgument(where + " is more than 1000 joints deep");
    bool seen[6] = {false, false, false, false, false, false};
    for (Channel c : s.channels) {
      if (seen[static_cast<int>(c)]) {
        throw InvalidArgument(where + " lists channel " + ChannelName(c) + " twice");
      }
      seen[static_cast<int>(c)] = true;
      if (!IsRotation(c) && j != 0) {
        throw InvalidArgument(where + " has a position channel; only the root may translate");
      }
    }
    if (FindPoint(s.name) != j) throw InvalidArgument(where + ": the name is used twice");
  }
  for (int e = 0; e < num_end_sites(); ++e) {
    const EndSite& s = end_sites_[e];
    const std::string problem = NameProblem(s.name);
    if (!problem.empty()) {
      throw InvalidArgument("Skeleton: End Site " + std::to_string(e) + " '" + QuotedName(s.name) +
                            "': " + problem);
    }
    const std::string where = "Skeleton: End Site " + std::to_string(e) + " '" + s.name + "'";
    if (s.parent < 0 || s.parent >= num_joints()) throw InvalidArgument(where + " has no valid parent");
    if (!finite(s.offset)) throw InvalidArgument(where + " has a non-finite offset");
    if (FindPoint(s.name) != num_joints() + e) throw InvalidArgument(where + ": the name is used twice");
  }
}

const std::string& Skeleton::point_name(int p) const {
  return p < num_joints() ? joints_.at(p).name : end_sites_.at(p - num_joints()).name;
}

int Skeleton::point_joint(int p) const {
  return p < num_joints() ? p : end_sites_.at(p - num_joints()).parent;
}

int Skeleton::FindJoint(const std::string& name) const {
  const int p = FindPoint(name);
  return p < num_joints() ? p : -1;
}

int Skeleton::FindPoint(const std::string& name) const {
  const auto it = point_index_.find(name);
  return it == point_index_.end() ? -1 : it->second;
}

std::string NameProblem(const std::string& name) {
  if (name.empty()) return "a name must not be empty";
  if (name.size() > static_cast<size_t>(kMaxNameBytes)) {
    return "a name of " + std::to_string(name.size()) + " bytes; at most " + std::to_string(kMaxNameBytes);
  }
  const auto* s = reinterpret_cast<const unsigned char*>(name.data());
  const size_t n = name.size();
  for (size_t i = 0; i < n;) {
    const unsigned c = s[i];
    if (c < 0x20 || c == 0x7F) return "a name must not hold control characters (NUL, tabs, line ends)";
    size_t extra;
    unsigned code, least;
    if (c < 0x80) {
      ++i;
      continue;
    } else if ((c & 0xE0) == 0xC0) {
      extra = 1, code = c & 0x1F, least = 0x80;
    } else if ((c & 0xF0) == 0xE0) {
      extra = 2, code = c & 0x0F, least = 0x800;
    } else if ((c & 0xF8) == 0xF0) {
      extra = 3, code = c & 0x07, least = 0x10000;
    } else {
      return "a name must be UTF-8 text (byte " + std::to_string(i) + " starts no character)";
    }
    if (i + extra >= n) return "a name must be UTF-8 text (it ends inside a character)";
    for (size_t k = 1; k <= extra; ++k) {
      if ((s[i + k] & 0xC0) != 0x80) return "a name must be UTF-8 text (byte " + std::to_string(i + k) + ")";
      code = (code << 6) | (s[i + k] & 0x3F);
    }
    if (code < least || code > 0x10FFFF || (code >= 0xD800 && code <= 0xDFFF)) {
      return "a name must be UTF-8 text (an overlong or invalid character at byte " + std::to_string(i) + ")";
    }
    i += extra + 1;
  }
  return "";
}

std::string QuotedName(std::string_view name) {
  std::string out;
  for (char c : name.substr(0, 40)) out += (c >= 32 && c < 127) ? c : '?';
  if (name.size() > 40) out += "...";
  return out;
}

namespace {
std::string KnownNames(const Skeleton& s, int count) {
  std::string out;
  for (int p = 0; p < count; ++p) out += (p ? ", " : "") + s.point_name(p);
  return out;
}
}  // namespace

int Skeleton::JointIndex(const std::string& name) const {
  const int j = FindJoint(name);
  if (j < 0) {
    throw InvalidArgument("unknown joint '" + name +
                          "'; the skeleton's joints are: " + KnownNames(*this, num_joints()));
  }
  return j;
}

int Skeleton::PointIndex(const std::string& name) const {
  const int p = FindPoint(name);
  if (p < 0) {
    throw InvalidArgument("unknown point '" + name +
                          "'; the skeleton's joints and End Sites are: " + KnownNames(*this, num_points()));
  }
  return p;
}

std::vector<Vec3> Skeleton::RestPositions() const {
  std::vector<Vec3> p(num_points());
  for (int j = 0; j < num_joints(); ++j) {
    p[j] = (j == 0 ? Vec3(0.0) : p[joints_[j].parent]) + joints_[j].offset;
  }
  for (int e = 0; e < num_end_sites(); ++e) {
    p[num_joints() + e] = p[end_sites_[e].parent] + end_sites_[e].offset;
  }
  return p;
}

Skeleton Skeleton::WithDofMap(DofMap map) const {
  if (map.num_joints() != num_joints()) {
    throw InvalidArgument("DofMap has " + std::to_string(map.num_joints()) + " joints but the skeleton has " +
                          std::to_string(num_joints()));
  }
  Skeleton s = *this;
  s.dof_map_ = std::move(map);
  return s;
}

Skeleton Skeleton::WithFileZUp(bool z_up) const {
  Skeleton s = *this;
  s.file_z_up_ = z_up;
  return s;
}

Skeleton Skeleton::WithSegmentMasses(std::vector<SegmentMass> masses) const {
  for (size_t i = 0; i < masses.size(); ++i) {
    const SegmentMass& m = masses[i];
    if (m.joint < 0 || m.joint >= num_joints() || !(m.fraction >= 0.0) || !std::isfinite(m.fraction) ||
        !std::isfinite(glm::length(m.local_com))) {
      throw InvalidArgument("segment mass " + std::to_string(i) + " '" + m.name +
                            "': needs a valid joint, a finite centre and a fraction >= 0");
    }
  }
  Skeleton s = *this;
  s.masses_ = std::move(masses);
  return s;
}

Skeleton Skeleton::Scaled(double factor) const {
  if (!(factor > 0.0) || !std::isfinite(factor)) {
    throw InvalidArgument("Skeleton::Scaled: factor must be a positive finite number");
  }
  Skeleton s = *this;
  for (auto& j : s.joints_) j.offset *= factor;
  for (auto& e : s.end_sites_) e.offset *= factor;
  for (auto& m : s.masses_) m.local_com *= factor;
  return s;
}

Skeleton Skeleton::WithOffsets(const std::vector<Vec3>& joint_offsets,
                               const std::vector<Vec3>& end_site_offsets) const {
  if (static_cast<int>(joint_offsets.size()) != num_joints() ||
      static_cast<int>(end_site_offsets.size()) != num_end_sites()) {
    throw InvalidArgument("Skeleton::WithOffsets: expected " + std::to_string(num_joints()) +
                          " joint offsets and " + std::to_string(num_end_sites()) + " End Site offsets");
  }
  Skeleton s = *this;
  for (int j = 0; j < num_joints(); ++j) s.joints_[j].offset = joint_offsets[j];
  for (int e = 0; e < num_end_sites(); ++e) s.end_sites_[e].offset = end_site_offsets[e];
  s.Validate();
  // Table masses follow the new bones; custom masses are kept as given.
  if (!masses_.empty() && IsCmuSkeleton(*this)) s.masses_ = DeLevaSegmentMasses(s);
  return s;
}

bool Skeleton::SameTopology(const Skeleton& other) const {
  if (num_joints() != other.num_joints() || num_end_sites() != other.num_end_sites()) return false;
  for (int j = 0; j < num_joints(); ++j) {
    if (joints_[j].name != other.joints_[j].name || joints_[j].parent != other.joints_[j].parent) {
      return false;
    }
  }
  for (int e = 0; e < num_end_sites(); ++e) {
    if (end_sites_[e].name != other.end_sites_[e].name ||
        end_sites_[e].parent != other.end_sites_[e].parent) {
      return false;
    }
  }
  return true;
}

bool IsCmuSkeleton(const Skeleton& skeleton) {
  constexpr int n = sizeof(kCmuJoints) / sizeof(kCmuJoints[0]);
  if (skeleton.num_joints() != n) return false;
  for (int j = 0; j < n; ++j) {
    if (!SameName(skeleton.joint_name(j), kCmuJoints[j])) return false;
  }
  return true;
}

DofMap Cmu40DofMap(const Skeleton& skeleton) {
  if (!IsCmuSkeleton(skeleton)) {
    throw InvalidArgument("Cmu40DofMap: the skeleton does not have the CMU joint names");
  }
  const double c20 = std::cos(20.0 * kPi / 180.0), s20 = std::sin(20.0 * kPi / 180.0);
  const double c30 = std::cos(30.0 * kPi / 180.0), s30 = std::sin(30.0 * kPi / 180.0);
  const std::vector<Vec3> ball = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  std::vector<std::vector<Vec3>> axes(skeleton.num_joints());
  auto set = [&](const char* name, std::vector<Vec3> a) { axes[skeleton.JointIndex(name)] = std::move(a); };
  for (const char* name : {"Hips", "LowerBack", "Neck", "LeftUpLeg", "LeftFoot", "RightUpLeg", "RightFoot",
                           "LeftArm", "LeftHand", "RightArm", "RightHand"}) {
    set(name, ball);
  }
  // ASF tibia axis Rz(+-20 deg) * x; radius axis Rx(-30 deg) * y. Signs make
  // flexion positive on the shipped clips (checked by the tests).
  set("LeftLeg", {Vec3(c20, s20, 0.0)});
  set("RightLeg", {Vec3(c20, -s20, 0.0)});
  set("LeftForeArm", {Vec3(0.0, -c30, s30)});
  set("RightForeArm", {Vec3(0.0, c30, -s30)});
  return DofMap(true, std::move(axes));
}

DofMap DefaultDofMap(const Skeleton& skeleton) {
  if (IsCmuSkeleton(skeleton)) return Cmu40DofMap(skeleton);
  std::vector<std::vector<Vec3>> axes(skeleton.num_joints());
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const auto& ch = skeleton.joint(j).channels;
    if (std::any_of(ch.begin(), ch.end(), IsRotation)) {
      axes[j] = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
    }
  }
  return DofMap(true, std::move(axes));
}

namespace {

// de Leva (1996), "Adjustments to Zatsiorsky-Seluyanov's segment inertia
// parameters", J. Biomech. 29(9), Table 4, male: mass fraction and centre of
// mass as a fraction of the way from the proximal to the distal point. The
// mapping onto CMU points is ours (docs/anthropometry.md).
struct DeLevaRow {
  const char* name;
  const char* body;
  const char* proximal;
  const char* distal;  // "mid" = midpoint of both hip joints
  double fraction;
  double com;
};
constexpr DeLevaRow kDeLeva[] = {
    {"head", "Head", "Head_End", "Neck", 0.0694, 0.5976},
    {"trunk", "Spine", "Neck", "mid", 0.4346, 0.4486},
    {"left_upper_arm", "LeftArm", "LeftArm", "LeftForeArm", 0.0271, 0.5772},
    {"left_forearm", "LeftForeArm", "LeftForeArm", "LeftHand", 0.0162, 0.4574},
    {"left_hand", "LeftFingerBase", "LeftFingerBase", "LeftHandIndex1", 0.0061, 0.7900},
    {"right_upper_arm", "RightArm", "RightArm", "RightForeArm", 0.0271, 0.5772},
    {"right_forearm", "RightForeArm", "RightForeArm", "RightHand", 0.0162, 0.4574},
    {"right_hand", "RightFingerBase", "RightFingerBase", "RightHandIndex1", 0.0061, 0.7900},
    {"left_thigh", "LeftUpLeg", "LeftUpLeg", "LeftLeg", 0.1416, 0.4095},
    {"left_shank", "LeftLeg", "LeftLeg", "LeftFoot", 0.0433, 0.4459},
    {"left_foot", "LeftFoot", "LeftFoot", "LeftToeBase_End", 0.0137, 0.4415},
    {"right_thigh", "RightUpLeg", "RightUpLeg", "RightLeg", 0.1416, 0.4095},
    {"right_shank", "RightLeg", "RightLeg", "RightFoot", 0.0433, 0.4459},
    {"right_foot", "RightFoot", "RightFoot", "RightToeBase_End", 0.0137, 0.4415},
};

// The table's rows on `skeleton`, its points found by `find` (a CMU name -> a point, or
// -1); false (and `missing` set to the CMU name) when one is not found.
template <typename Find>
bool DeLevaRows(const Skeleton& skeleton, Find find, std::vector<SegmentMass>* out, std::string* missing) {
  const std::vector<Vec3> rest = skeleton.RestPositions();
  auto one = [&](const char* name, Vec3* at) {
    const int p = find(name);
    if (p < 0) *missing = name;
    if (p >= 0) *at = rest[p];
    return p >= 0;
  };
  auto point = [&](const char* name, Vec3* at) {
    if (std::string(name) != "mid") return one(name, at);
    Vec3 left, right;
    if (!one("LeftUpLeg", &left) || !one("RightUpLeg", &right)) return false;
    *at = 0.5 * (left + right);
    return true;
  };
  out->clear();
  for (const DeLevaRow& r : kDeLeva) {
    Vec3 a, b;
    if (!point(r.proximal, &a) || !point(r.distal, &b)) return false;
    const int body = find(r.body);
    if (body < 0 || body >= skeleton.num_joints()) {
      *missing = r.body;
      return false;
    }
    // Rest rotations are the identity, so world = local orientation here.
    out->push_back({r.name, body, a + r.com * (b - a) - rest[body], r.fraction});
  }
  return true;
}

}  // namespace

std::vector<SegmentMass> DeLevaSegmentMasses(const Skeleton& skeleton) {
  if (!IsCmuSkeleton(skeleton)) return {};
  auto find = [&](const std::string& name) {
    // The finger joints may carry their 2008 names.
    int p = skeleton.FindPoint(name);
    if (p < 0 && name == "LeftHandIndex1") p = skeleton.FindPoint("LFingers");
    if (p < 0 && name == "RightHandIndex1") p = skeleton.FindPoint("RFingers");
    return p;
  };
  std::vector<SegmentMass> out;
  std::string missing;
  return DeLevaRows(skeleton, find, &out, &missing) ? out : std::vector<SegmentMass>{};  // unexpected layout
}

std::vector<SegmentMass> DeLevaSegmentMasses(const Skeleton& skeleton,
                                             const std::unordered_map<std::string, std::string>& names) {
  auto find = [&](const std::string& name) {
    const auto it = names.find(name);
    return skeleton.FindPoint(it == names.end() ? name : it->second);
  };
  std::vector<SegmentMass> out;
  std::string missing;
  if (!DeLevaRows(skeleton, find, &out, &missing)) {
    const auto it = names.find(missing);
    throw InvalidArgument("segment masses: the skeleton has no " +
                          (it == names.end() ? "point '" + missing + "'" : "point '" + it->second + "'") +
                          " for de Leva's table (the CMU point '" + missing +
                          "'); name the rig's point for it");
  }
  return out;
}

}  // namespace motionrecon
