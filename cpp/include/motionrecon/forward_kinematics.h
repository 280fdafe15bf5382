// Forward kinematics (FK) and its analytic Jacobian.
//
// Model/data split: the Skeleton is read-only; every result and scratch
// buffer lives in an FkWorkspace, one per thread. After construction no call
// here allocates.
//
// FK of one pose: world rotation of joint j
//   R_j = R_parent(j) * q_j,         R_root = q_root,
// world position
//   p_j = p_parent(j) + R_parent(j) offset_j,   p_root = root_position
// (root_position is the root joint's world position; readers of BVH add
// the root OFFSET to the position channels, see motion.h),
// and End Site e: p_e = p_parent(e) + R_parent(e) offset_e.
//
// Jacobian with respect to the DOF vector theta of the skeleton's DOF map
// (dof_map.h: q_j = q_j_base * exp(B_j theta_j), root = root_base + t).
// With phi_j = B_j theta_j and Jr the right Jacobian of SO(3), the world
// axis of DOF k of joint j is
//   w_k = R_j Jr(phi_j) b_k,
// and for every point i that moves with joint j's subtree
//   d p_i / d theta_k = w_k x (p_i - p_j).
// Root translation columns are the identity.
#pragma once

#include <vector>

#include "motionrecon/motion.h"
#include "motionrecon/skeleton.h"

namespace motionrecon {

class FrameKinematics;  // (cpp/src/cost_functions.h)

// Results and scratch of the algorithms below. A workspace belongs to the
// Skeleton object it was built from; passing another skeleton object (even
// an equal copy) throws InvalidArgument.
class FkWorkspace {
 public:
  explicit FkWorkspace(const Skeleton& skeleton);

  // Results of the last ForwardKinematics / PoseWithDofs call.
  std::vector<Quat> local_rotations;   // J (the pose actually evaluated)
  std::vector<Quat> global_rotations;  // J, joint frame -> world
  std::vector<Vec3> positions;         // J + E points, metres, world frame
  // Results of the last DofAxes call, one per DOF (size num_dofs).
  std::vector<Vec3> dof_axes;  // w_k (unit vectors for hinge/ball at 0)
  std::vector<int> dof_joint;  // joint moved by DOF k (-1 for root translation)

 private:
  // The algorithms below read the plan; nothing else does.
  friend void ForwardKinematics(const Skeleton&, const Vec3&, const Quat*, FkWorkspace*);
  friend void PoseWithDofs(const Skeleton&, const Vec3&, const Quat*, const double*, FkWorkspace*);
  friend void DofAxes(const Skeleton&, const double*, FkWorkspace*);
  friend void PointJacobian(const Skeleton&, const Vec3&, const Quat*, const double*, const int*, int,
                            FkWorkspace*, double*, double*);
  friend Vec3 CentreOfMass(const Skeleton&, const FkWorkspace&);

  // Throws InvalidArgument unless this workspace was built for `skeleton`.
  void CheckOwner(const Skeleton& skeleton) const;
  // Moves the workspace to another skeleton object whose only difference is its offsets, with
  // the same ones zero (the whole-clip solve's proportions scale the reference's): the plan
  // stays valid, so nothing is rebuilt. Private: the caller vouches for the topology and DOF
  // map (checked here: the counts, the parents and the zero offsets).
  friend class FrameKinematics;
  void Rebind(const Skeleton& skeleton);
  std::vector<int> parents;  // of every point (joints, then End Sites)
  // B_j theta_j (DofMap::JointIncrement), the DOF values themselves for axes x, y, z.
  Vec3 Increment(const DofMap& map, int j, const double* theta) const;

  // The plan, derived from the skeleton at construction: for each point
  // p, the chain of ancestor joints (nearest first) that carry DOF, at
  // ancestors[ancestor_begin[p] .. ancestor_begin[p + 1]) (one array: a
  // workspace costs a handful of allocations); the joints that carry DOF;
  // which joints sit on their parent (zero offset); which joints have the
  // axes x, y, z in that order (their increment is their three DOF values,
  // their DOF axes the columns of R_j Jr).
  std::vector<int> ancestors, ancestor_begin;
  std::vector<int> dof_joints;
  std::vector<char> zero_offset;
  std::vector<char> unit_axes;
  int num_joints = 0;
  int num_points = 0;
  int num_dofs = 0;
  const Skeleton* owner = nullptr;  // the skeleton object this workspace was built for
  // Right-Jacobian coefficients of each joint's increment, left by
  // PoseWithDofs for DofAxes (one sine/cosine per joint for both).
  std::vector<double> jr_a, jr_b;
};

// FK of one pose. `local_rotations` has J unit quaternions.
void ForwardKinematics(const Skeleton& skeleton, const Vec3& root_position, const Quat* local_rotations,
                       FkWorkspace* workspace);

// FK of every frame of a motion: writes F x (J + E) x 3 doubles (metres,
// frame-major, point order of Skeleton::point_name) to `positions`.
void ForwardKinematicsMotion(const Motion& motion, double* positions);

// Centre of mass (metres, world) of the pose last evaluated in `workspace`
// (eq. 10 of the paper without the root split): sum_i m_i (p_j(i) + R_j(i)
// c_i) / sum_i m_i over the skeleton's segment masses. Throws
// InvalidArgument if the skeleton has no segment masses.
Vec3 CentreOfMass(const Skeleton& skeleton, const FkWorkspace& workspace);

// Centre of mass of every frame: writes F x 3 doubles to `com`.
void CentreOfMassMotion(const Motion& motion, double* com);

// Applies a DOF vector to a base pose (dof_map.h) and runs FK on the result.
// `theta` has skeleton.dof_map().num_dofs() values; nullptr means zero.
void PoseWithDofs(const Skeleton& skeleton, const Vec3& base_root, const Quat* base_rotations,
                  const double* theta, FkWorkspace* workspace);

// After PoseWithDofs with the same theta (it relies on what that call left
// in the workspace): fills workspace->dof_axes.
void DofAxes(const Skeleton& skeleton, const double* theta, FkWorkspace* workspace);

// Positions and Jacobian of chosen points at base (+) theta.
//   points:    n point indices (joints or End Sites)
//   positions: n x 3 output (metres), may be nullptr
//   jacobian:  (3 n) x N output, row-major, N = num_dofs; row 3 i + c is
//              coordinate c of point i. Entries of DOF that do not move a
//              point are set to zero.
// Runs PoseWithDofs and DofAxes internally.
void PointJacobian(const Skeleton& skeleton, const Vec3& base_root, const Quat* base_rotations,
                   const double* theta, const int* points, int n, FkWorkspace* workspace, double* positions,
                   double* jacobian);

}  // namespace motionrecon
