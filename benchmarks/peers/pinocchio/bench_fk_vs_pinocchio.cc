// motionrecon vs Pinocchio on the same kinematic tree (the CMU skeleton with
// the 40-DOF map; benchmarks/pinocchio_model.py describes the mapping), in
// one binary with the same compiler flags. Before timing, both libraries
// evaluate the same pose and their 38 point positions must agree.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <numeric>

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include "motionrecon/bvh.h"
#include "motionrecon/forward_kinematics.h"

namespace {

namespace mr = motionrecon;
namespace pin = pinocchio;

Eigen::Matrix3d ToEigen(const mr::Quat& q) {
  return Eigen::Quaterniond(q.w, q.x, q.y, q.z).toRotationMatrix();
}
Eigen::Vector3d ToEigen(const mr::Vec3& v) { return Eigen::Vector3d(v.x, v.y, v.z); }

struct Fixture {
  mr::Motion motion = mr::ReadBvh(std::string(MOTIONRECON_DATA_DIR) + "/mocap/cmu_10_01_soccer_kick.bvh");
  const mr::Skeleton& s = motion.skeleton();
  int frame = 200;
  std::vector<double> theta;
  pin::Model model;
  std::vector<pin::FrameIndex> frames;
  Eigen::VectorXd q;
  std::vector<int> points17;
  // The evaluated pose base (+) theta as local rotations and root: what a
  // Pinocchio configuration holds.
  std::vector<mr::Quat> pose;
  mr::Vec3 pose_root{0.0};

  Fixture() {
    const mr::DofMap& dm = s.dof_map();
    theta.assign(dm.num_dofs(), 0.0);
    for (int i = 0; i < dm.num_dofs(); ++i) theta[i] = 0.3 * std::sin(1.7 * i + 0.4);
    const mr::Quat* base = motion.frame_rotations(frame);
    std::vector<std::pair<pin::JointIndex, pin::SE3>> attach(s.num_joints());
    std::vector<double> qv;
    for (int j = 0; j < s.num_joints(); ++j) {
      const int k = dm.joint_dofs(j);
      const mr::Vec3 inc = k ? dm.JointIncrement(j, theta.data()) : mr::Vec3(0.0);
      const mr::Quat e = mr::QuatExp(inc);
      if (j == 0) {
        const pin::JointIndex id = model.addJoint(0, pin::JointModelFreeFlyer(), pin::SE3::Identity(), s.joint_name(0));
        attach[0] = {id, pin::SE3::Identity()};
        const mr::Quat r = base[0] * e;
        const mr::Vec3 p = motion.root_position(frame) + mr::Vec3(theta[0], theta[1], theta[2]);
        for (double v : {p.x, p.y, p.z, r.x, r.y, r.z, r.w}) qv.push_back(v);
        continue;
      }
      const auto& [pid, m_parent] = attach[s.parent(j)];
      const pin::SE3 origin = m_parent * pin::SE3(Eigen::Matrix3d::Identity(), ToEigen(s.offset(j)));
      const pin::SE3 frame_j = origin * pin::SE3(ToEigen(base[j]), Eigen::Vector3d::Zero());
      if (k == 0) {
        attach[j] = {pid, frame_j};
      } else if (k == 3) {
        attach[j] = {model.addJoint(pid, pin::JointModelSpherical(), frame_j, s.joint_name(j)), pin::SE3::Identity()};
        for (double v : {e.x, e.y, e.z, e.w}) qv.push_back(v);
      } else {
        attach[j] = {model.addJoint(pid, pin::JointModelRevoluteUnaligned(ToEigen(dm.axes(j)[0])), frame_j,
                                    s.joint_name(j)),
                     pin::SE3::Identity()};
        qv.push_back(theta[dm.joint_offset(j)]);
      }
    }
    for (int p = 0; p < s.num_points(); ++p) {
      pin::JointIndex jid;
      pin::SE3 placement;
      if (p == 0) {
        jid = attach[0].first;
        placement = pin::SE3::Identity();
      } else {
        const int pj = p < s.num_joints() ? s.parent(p) : s.point_joint(p);
        const mr::Vec3 off = p < s.num_joints() ? s.offset(p) : s.end_site(p - s.num_joints()).offset;
        jid = attach[pj].first;
        placement = attach[pj].second * pin::SE3(Eigen::Matrix3d::Identity(), ToEigen(off));
      }
      frames.push_back(model.addFrame(pin::Frame(s.point_name(p), jid, placement, pin::OP_FRAME)));
    }
    q = Eigen::Map<Eigen::VectorXd>(qv.data(), qv.size());
    for (const char* n : {"Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg",
                          "RightFoot", "RightToeBase", "Neck", "Head", "LeftArm", "LeftForeArm", "LeftHand",
                          "RightArm", "RightForeArm", "RightHand"}) {
      points17.push_back(s.PointIndex(n));
    }
    mr::FkWorkspace ws(s);
    mr::PoseWithDofs(s, motion.root_position(frame), motion.frame_rotations(frame), theta.data(), &ws);
    pose = ws.local_rotations;
    pose_root = ws.positions[0];
    Check();
  }

  void Check() const {
    pin::Data data(model);
    pin::forwardKinematics(model, data, q);
    pin::updateFramePlacements(model, data);
    mr::FkWorkspace ws(s);
    mr::PoseWithDofs(s, motion.root_position(frame), motion.frame_rotations(frame), theta.data(), &ws);
    double worst = 0.0;
    for (int p = 0; p < s.num_points(); ++p) {
      worst = std::max(worst, (data.oMf[frames[p]].translation() - ToEigen(ws.positions[p])).norm());
    }
    if (!(worst < 1e-12) || model.nv != s.dof_map().num_dofs()) {
      std::fprintf(stderr, "the two models disagree: max point distance %g m, nv %d\n", worst, model.nv);
      std::exit(1);
    }
  }
};

Fixture& F() {
  static Fixture f;
  return f;
}

// ---- forward kinematics of one pose (all 38 points) ------------------------
// Ours from the local rotations of the pose (what a Pinocchio configuration holds).
void BM_Ours_FkPose(benchmark::State& st) {
  auto& f = F();
  mr::FkWorkspace ws(f.s);
  for (auto _ : st) {
    mr::ForwardKinematics(f.s, f.pose_root, f.pose.data(), &ws);
    benchmark::DoNotOptimize(ws.positions.data());
  }
}
// Ours from base pose + DOF vector (one exp per DOF joint more).
void BM_Ours_Fk(benchmark::State& st) {
  auto& f = F();
  mr::FkWorkspace ws(f.s);
  for (auto _ : st) {
    mr::PoseWithDofs(f.s, f.motion.root_position(f.frame), f.motion.frame_rotations(f.frame), f.theta.data(), &ws);
    benchmark::DoNotOptimize(ws.positions.data());
  }
}
void BM_Pinocchio_Fk(benchmark::State& st) {
  auto& f = F();
  pin::Data data(f.model);
  for (auto _ : st) {
    pin::forwardKinematics(f.model, data, f.q);
    pin::updateFramePlacements(f.model, data);
    benchmark::DoNotOptimize(data.oMf.data());
  }
}

// ---- FK + joint Jacobian (world axis of every DOF) -------------------------
void BM_Ours_FkDofAxes(benchmark::State& st) {
  auto& f = F();
  mr::FkWorkspace ws(f.s);
  for (auto _ : st) {
    mr::PoseWithDofs(f.s, f.motion.root_position(f.frame), f.motion.frame_rotations(f.frame), f.theta.data(), &ws);
    mr::DofAxes(f.s, f.theta.data(), &ws);
    benchmark::DoNotOptimize(ws.dof_axes.data());
  }
}
// The same pose given directly (theta = 0 on it): the tangent-space Jacobian,
// which is what computeJointJacobians computes from a configuration.
void BM_Ours_FkDofAxesTangent(benchmark::State& st) {
  auto& f = F();
  mr::FkWorkspace ws(f.s);
  for (auto _ : st) {
    mr::ForwardKinematics(f.s, f.pose_root, f.pose.data(), &ws);
    mr::DofAxes(f.s, nullptr, &ws);
    benchmark::DoNotOptimize(ws.dof_axes.data());
  }
}
void BM_Pinocchio_ComputeJointJacobians(benchmark::State& st) {
  auto& f = F();
  pin::Data data(f.model);
  for (auto _ : st) {
    pin::computeJointJacobians(f.model, data, f.q);
    benchmark::DoNotOptimize(data.J.data());
  }
}

// ---- FK + dense point Jacobian (3 x 40 per point) ---------------------------
std::vector<int> Points(const Fixture& f, int which) {
  if (which == 1) return f.points17;
  std::vector<int> all(f.s.num_points());
  std::iota(all.begin(), all.end(), 0);
  return all;
}
void BM_Ours_FkPointJacobian(benchmark::State& st) {
  auto& f = F();
  const auto points = Points(f, static_cast<int>(st.range(0)));
  mr::FkWorkspace ws(f.s);
  const int nd = f.s.dof_map().num_dofs();
  std::vector<double> pos(points.size() * 3), jac(points.size() * 3 * nd);
  for (auto _ : st) {
    mr::PointJacobian(f.s, f.motion.root_position(f.frame), f.motion.frame_rotations(f.frame), f.theta.data(),
                      points.data(), static_cast<int>(points.size()), &ws, pos.data(), jac.data());
    benchmark::DoNotOptimize(jac.data());
  }
  st.counters["points"] = static_cast<double>(points.size());
}
void BM_Pinocchio_FkPointJacobian(benchmark::State& st) {
  auto& f = F();
  const auto points = Points(f, static_cast<int>(st.range(0)));
  pin::Data data(f.model);
  std::vector<pin::Data::Matrix6x> jac(points.size(), pin::Data::Matrix6x::Zero(6, f.model.nv));
  for (auto _ : st) {
    pin::computeJointJacobians(f.model, data, f.q);
    pin::updateFramePlacements(f.model, data);
    for (size_t i = 0; i < points.size(); ++i) {
      pin::getFrameJacobian(f.model, data, f.frames[points[i]], pin::LOCAL_WORLD_ALIGNED, jac[i]);
    }
    benchmark::DoNotOptimize(jac.data());
  }
  st.counters["points"] = static_cast<double>(points.size());
}

BENCHMARK(BM_Ours_FkPose);
BENCHMARK(BM_Ours_Fk);
BENCHMARK(BM_Pinocchio_Fk);
BENCHMARK(BM_Ours_FkDofAxes);
BENCHMARK(BM_Ours_FkDofAxesTangent);
BENCHMARK(BM_Pinocchio_ComputeJointJacobians);
BENCHMARK(BM_Ours_FkPointJacobian)->Arg(0)->Arg(1);
BENCHMARK(BM_Pinocchio_FkPointJacobian)->Arg(0)->Arg(1);

}  // namespace

BENCHMARK_MAIN();
