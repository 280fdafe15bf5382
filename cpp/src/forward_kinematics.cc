#include "motionrecon/forward_kinematics.h"

#include <algorithm>

#include "motionrecon/status.h"

namespace motionrecon {

FkWorkspace::FkWorkspace(const Skeleton& skeleton)
    : local_rotations(skeleton.num_joints(), IdentityQuat()),
      global_rotations(skeleton.num_joints(), IdentityQuat()),
      positions(skeleton.num_points(), Vec3(0.0)),
      dof_axes(skeleton.dof_map().num_dofs(), Vec3(0.0)),
      dof_joint(skeleton.dof_map().num_dofs(), -1),
      num_joints(skeleton.num_joints()),
      num_points(skeleton.num_points()),
      num_dofs(skeleton.dof_map().num_dofs()),
      owner(&skeleton),
      jr_a(skeleton.num_joints(), 0.5),
      jr_b(skeleton.num_joints(), 1.0 / 6.0) {
  const DofMap& map = skeleton.dof_map();
  zero_offset.reserve(num_joints);
  unit_axes.reserve(num_joints);
  dof_joints.reserve(num_joints);
  for (int j = 0; j < num_joints; ++j) {
    for (int k = 0; k < map.joint_dofs(j); ++k) dof_joint[map.joint_offset(j) + k] = j;
    if (map.joint_dofs(j) > 0) dof_joints.push_back(j);
    zero_offset.push_back(j > 0 && skeleton.offset(j) == Vec3(0.0));
    const auto& axes = map.axes(j);
    unit_axes.push_back(axes.size() == 3 && axes[0] == Vec3(1, 0, 0) && axes[1] == Vec3(0, 1, 0) &&
                        axes[2] == Vec3(0, 0, 1));
  }
  // Per point, the joints with DOF that move it (Skeleton::FirstMovingJoint and up).
  ancestor_begin.reserve(num_points + 1);
  ancestors.reserve(static_cast<size_t>(num_points) * 4);
  for (int p = 0; p < num_points; ++p) {
    ancestor_begin.push_back(static_cast<int>(ancestors.size()));
    for (int a = skeleton.FirstMovingJoint(p); a >= 0; a = skeleton.parent(a)) {
      if (map.joint_dofs(a) > 0) ancestors.push_back(a);
    }
  }
  ancestor_begin.push_back(static_cast<int>(ancestors.size()));
  parents.reserve(num_points);
  for (int p = 0; p < num_points; ++p) parents.push_back(skeleton.FirstMovingJoint(p));
}

void FkWorkspace::Rebind(const Skeleton& skeleton) {
  bool same = skeleton.num_joints() == num_joints && skeleton.num_points() == num_points &&
              skeleton.dof_map().num_dofs() == num_dofs;
  for (int p = 0; same && p < num_points; ++p) same = skeleton.FirstMovingJoint(p) == parents[p];
  for (int j = 0; same && j < num_joints; ++j)
    same = (j > 0 && skeleton.offset(j) == Vec3(0.0)) == static_cast<bool>(zero_offset[j]);
  if (!same) throw InvalidArgument("FkWorkspace::Rebind: the skeleton differs in more than its offsets");
  owner = &skeleton;
}

void FkWorkspace::CheckOwner(const Skeleton& skeleton) const {
  if (owner != &skeleton) {
    throw InvalidArgument("FkWorkspace was built for another Skeleton object; build one per skeleton");
  }
}

// For the axes x, y, z it is the joint's three DOF values, the same numbers
// DofMap::JointIncrement gives (products by 1 and sums with 0).
Vec3 FkWorkspace::Increment(const DofMap& map, int j, const double* theta) const {
  if (unit_axes[j]) {
    const double* t = theta + map.joint_offset(j);
    return Vec3(t[0], t[1], t[2]);
  }
  return map.JointIncrement(j, theta);
}

void ForwardKinematics(const Skeleton& skeleton, const Vec3& root_position, const Quat* local_rotations,
                       FkWorkspace* ws) {
  ws->CheckOwner(skeleton);
  const int nj = ws->num_joints;
  if (ws->local_rotations.data() != local_rotations) {
    std::copy(local_rotations, local_rotations + nj, ws->local_rotations.begin());
  }
  const auto& joints = skeleton.joints();
  ws->global_rotations[0] = ws->local_rotations[0];
  ws->positions[0] = root_position;
  for (int j = 1; j < nj; ++j) {
    const int p = joints[j].parent;
    ws->global_rotations[j] = ws->global_rotations[p] * ws->local_rotations[j];
    // Joints that sit on their parent (zero offset) need no rotation.
    ws->positions[j] =
        ws->zero_offset[j] ? ws->positions[p] : ws->positions[p] + ws->global_rotations[p] * joints[j].offset;
  }
  const auto& ends = skeleton.end_sites();
  for (size_t e = 0; e < ends.size(); ++e) {
    const int p = ends[e].parent;
    ws->positions[nj + e] = ws->positions[p] + ws->global_rotations[p] * ends[e].offset;
  }
}

void ForwardKinematicsMotion(const Motion& motion, double* positions) {
  const Skeleton& s = motion.skeleton();
  FkWorkspace ws(s);
  const int np = s.num_points();
  for (int f = 0; f < motion.num_frames(); ++f) {
    ForwardKinematics(s, motion.root_position(f), motion.frame_rotations(f), &ws);
    double* out = positions + static_cast<size_t>(f) * np * 3;
    for (int p = 0; p < np; ++p) {
      out[3 * p] = ws.positions[p].x;
      out[3 * p + 1] = ws.positions[p].y;
      out[3 * p + 2] = ws.positions[p].z;
    }
  }
}

Vec3 CentreOfMass(const Skeleton& skeleton, const FkWorkspace& ws) {
  ws.CheckOwner(skeleton);
  const auto& masses = skeleton.segment_masses();
  if (masses.empty()) {
    throw InvalidArgument("the skeleton has no segment masses; set them with WithSegmentMasses");
  }
  Vec3 sum(0.0);
  double total = 0.0;
  for (const SegmentMass& m : masses) {
    sum += m.fraction * (ws.positions[m.joint] + ws.global_rotations[m.joint] * m.local_com);
    total += m.fraction;
  }
  if (!(total > 0.0)) throw InvalidArgument("the segment masses sum to zero");
  return sum / total;
}

void CentreOfMassMotion(const Motion& motion, double* com) {
  const Skeleton& s = motion.skeleton();
  FkWorkspace ws(s);
  for (int f = 0; f < motion.num_frames(); ++f) {
    ForwardKinematics(s, motion.root_position(f), motion.frame_rotations(f), &ws);
    const Vec3 c = CentreOfMass(s, ws);
    com[3 * f] = c.x;
    com[3 * f + 1] = c.y;
    com[3 * f + 2] = c.z;
  }
}

void PoseWithDofs(const Skeleton& skeleton, const Vec3& base_root, const Quat* base_rotations,
                  const double* theta, FkWorkspace* ws) {
  ws->CheckOwner(skeleton);
  const DofMap& map = skeleton.dof_map();
  Vec3 root = base_root;
  std::copy(base_rotations, base_rotations + ws->num_joints, ws->local_rotations.begin());
  if (theta) {
    for (int j : ws->dof_joints) {
      ws->local_rotations[j] =
          base_rotations[j] * QuatExp(ws->Increment(map, j, theta), &ws->jr_a[j], &ws->jr_b[j]);
    }
  }
  if (theta && map.root_translation()) root += Vec3(theta[0], theta[1], theta[2]);
  ForwardKinematics(skeleton, root, ws->local_rotations.data(), ws);
}

void DofAxes(const Skeleton& skeleton, const double* theta, FkWorkspace* ws) {
  ws->CheckOwner(skeleton);
  const DofMap& map = skeleton.dof_map();
  if (map.root_translation()) {
    ws->dof_axes[0] = Vec3(1, 0, 0);
    ws->dof_axes[1] = Vec3(0, 1, 0);
    ws->dof_axes[2] = Vec3(0, 0, 1);
  }
  for (int j : ws->dof_joints) {
    const int k = map.joint_dofs(j);
    const auto& axes = map.axes(j);
    Mat3 r = glm::mat3_cast(ws->global_rotations[j]);
    // Jr(phi) b = b when phi is zero or parallel to b (a hinge).
    if (theta && k > 1) r = r * RightJacobian(ws->Increment(map, j, theta), ws->jr_a[j], ws->jr_b[j]);
    Vec3* out = &ws->dof_axes[map.joint_offset(j)];
    if (ws->unit_axes[j]) {
      // r times x, y, z: its columns.
      out[0] = r[0];
      out[1] = r[1];
      out[2] = r[2];
      continue;
    }
    for (int i = 0; i < k; ++i) out[i] = r * axes[i];
  }
}

void PointJacobian(const Skeleton& skeleton, const Vec3& base_root, const Quat* base_rotations,
                   const double* theta, const int* points, int n, FkWorkspace* ws, double* positions,
                   double* jacobian) {
  PoseWithDofs(skeleton, base_root, base_rotations, theta, ws);
  DofAxes(skeleton, theta, ws);
  const DofMap& map = skeleton.dof_map();
  const int nd = ws->num_dofs;
  for (int i = 0; i < n; ++i) {
    const int p = points[i];
    const Vec3& x = ws->positions[p];
    if (positions) {
      positions[3 * i] = x.x;
      positions[3 * i + 1] = x.y;
      positions[3 * i + 2] = x.z;
    }
    if (!jacobian) continue;
    double* r0 = jacobian + static_cast<size_t>(3 * i) * nd;
    double* r1 = r0 + nd;
    double* r2 = r1 + nd;
    std::fill(r0, r0 + 3 * nd, 0.0);
    if (map.root_translation()) r0[0] = r1[1] = r2[2] = 1.0;
    for (int c = ws->ancestor_begin[p]; c < ws->ancestor_begin[p + 1]; ++c) {
      const int a = ws->ancestors[c];
      const Vec3 lever = x - ws->positions[a];
      const int o = map.joint_offset(a);
      for (int k = 0; k < map.joint_dofs(a); ++k) {
        const Vec3 col = glm::cross(ws->dof_axes[o + k], lever);
        r0[o + k] = col.x;
        r1[o + k] = col.y;
        r2[o + k] = col.z;
      }
    }
  }
}

}  // namespace motionrecon
