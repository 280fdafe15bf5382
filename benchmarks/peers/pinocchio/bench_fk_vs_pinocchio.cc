// motionrecon vs Pinocchio on the same kinematic tree (the CMU skeleton with
// the 40-DOF map; benchmarks/pinocchio_model.py describes the mapping), in
// one binary with the same compiler flags. Every benchmark of ours has a
// Pinocchio counterpart that computes the same quantity (BM_Ours_X and
// BM_Pinocchio_X); benchmarks/run_fk_benchmarks.py runs them interleaved and
// pairs them by repetition.
//
// Two Pinocchio models of the tree. For the rows that start from the base
// pose and theta, the base pose is part of the model (joint placements; the
// root a translation joint, then a spherical one), so its neutral
// configuration q0 is the base pose and integrate(q0, theta) is our
// base (+) theta; d/dtheta of anything is then its tangent Jacobian at that
// configuration times dIntegrate/dv. For the rows that start from the
// evaluated pose itself, the usual model with a free-flyer root (one joint
// fewer; its integrate is the SE(3) exponential, which is not our
// parametrisation, but these rows do not integrate). Before timing, the
// fixture checks that both libraries agree on the points, the joint axes
// (tangent and exact) and the point Jacobians, and exits with a message if
// they do not.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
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

[[noreturn]] void Disagree(const char* what, double worst, double tolerance) {
  std::fprintf(stderr, "the two libraries disagree on %s: max difference %g > %g\n", what, worst, tolerance);
  std::exit(1);
}

// Pinocchio's exact d/dtheta from its tangent-space Jacobian J (6 x nv, the
// columns at q0 (+) theta): J * dIntegrate_dv(q0, theta). dIntegrateTransport
// multiplies from the left (it transports the rows of an nv-row matrix), so it
// is applied to J^T with -theta: for every joint of this model the block of
// dIntegrate_dv is Jexp3(v) (spherical) or the identity (translation,
// revolute), and Jexp3(-v) = Jexp3(v)^T. The fixture checks the result
// against the plain product with dIntegrate.
template <typename Matrix>
void ExactFromTangent(const pin::Model& model, const Eigen::VectorXd& q0, const Eigen::VectorXd& minus_theta,
                      Matrix& jacobian) {
  pin::dIntegrateTransport(model, q0, minus_theta, jacobian.transpose(), pin::ARG1);
}

struct PinModel {
  pin::Model model;
  std::vector<pin::FrameIndex> frames;  // one per point
};

struct Fixture {
  mr::Motion motion = mr::ReadBvh(std::string(MOTIONRECON_DATA_DIR) + "/mocap/cmu_10_01_soccer_kick.bvh");
  const mr::Skeleton& s = motion.skeleton();
  int frame = 200;
  std::vector<double> theta;
  Eigen::VectorXd theta_v;
  PinModel based;  // the base pose in the model (translation + spherical root)
  PinModel posed;  // free-flyer root
  const pin::Model& model = based.model;
  const std::vector<pin::FrameIndex>& frames = based.frames;
  Eigen::VectorXd q0;       // neutral of `based` = the base pose
  Eigen::VectorXd q;        // integrate(q0, theta), for `based`
  Eigen::VectorXd q_posed;  // the same pose for `posed`
  std::vector<int> points17;
  // The evaluated pose base (+) theta as local rotations and root: what a
  // Pinocchio configuration holds.
  std::vector<mr::Quat> pose;
  mr::Vec3 pose_root{0.0};

  const mr::Vec3& base_root() const { return motion.root_position(frame); }
  const mr::Quat* base_rotations() const { return motion.frame_rotations(frame); }

  Fixture() {
    const mr::DofMap& dm = s.dof_map();
    theta.assign(dm.num_dofs(), 0.0);
    for (int i = 0; i < dm.num_dofs(); ++i) theta[i] = 0.3 * std::sin(1.7 * i + 0.4);
    theta_v = Eigen::Map<const Eigen::VectorXd>(theta.data(), theta.size());
    BuildModel(false, &based);
    BuildModel(true, &posed);
    q0 = pin::neutral(model);
    q.resize(model.nq);
    pin::integrate(model, q0, theta_v, q);
    for (const char* n : {"Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg",
                          "RightFoot", "RightToeBase", "Neck", "Head", "LeftArm", "LeftForeArm", "LeftHand",
                          "RightArm", "RightForeArm", "RightHand"}) {
      points17.push_back(s.PointIndex(n));
    }
    mr::FkWorkspace ws(s);
    mr::PoseWithDofs(s, base_root(), base_rotations(), theta.data(), &ws);
    pose = ws.local_rotations;
    pose_root = ws.positions[0];
    // Free flyer: world position, then the root rotation (x, y, z, w); the
    // other joints' entries are those of q.
    q_posed.resize(posed.model.nq);
    q_posed << ToEigen(pose_root), pose[0].x, pose[0].y, pose[0].z, pose[0].w, q.tail(q.size() - 7);
    Check();
  }

  // The root: a translation joint at the base root position, then a
  // spherical joint with the base rotation; or (free_flyer) a free flyer at
  // the origin. The other joints as in pinocchio_model.py.
  void BuildModel(bool free_flyer, PinModel* out) const {
    pin::Model& built = out->model;
    const mr::DofMap& dm = s.dof_map();
    if (!dm.root_translation() || dm.joint_dofs(0) != 3) {
      std::fprintf(stderr, "the root must carry translation and 3 rotational DOF\n");
      std::exit(1);
    }
    const mr::Quat* base = base_rotations();
    // attach[j] = (Pinocchio joint, placement of joint j's frame in it)
    std::vector<std::pair<pin::JointIndex, pin::SE3>> attach(s.num_joints());
    for (int j = 0; j < s.num_joints(); ++j) {
      const int k = dm.joint_dofs(j);
      pin::JointIndex pid;
      pin::SE3 frame_j;
      if (j == 0 && free_flyer) {
        attach[0] = {built.addJoint(0, pin::JointModelFreeFlyer(), pin::SE3::Identity(), s.joint_name(0)),
                     pin::SE3::Identity()};
        continue;
      }
      if (j == 0) {
        const pin::SE3 at_base_root(Eigen::Matrix3d::Identity(), ToEigen(base_root()));
        pid = built.addJoint(0, pin::JointModelTranslation(), at_base_root, s.joint_name(0) + "_translation");
        frame_j = pin::SE3(ToEigen(base[0]), Eigen::Vector3d::Zero());
      } else {
        const auto& [parent_joint, m_parent] = attach[s.parent(j)];
        pid = parent_joint;
        frame_j = m_parent * pin::SE3(Eigen::Matrix3d::Identity(), ToEigen(s.offset(j))) *
                  pin::SE3(ToEigen(base[j]), Eigen::Vector3d::Zero());
      }
      if (k == 0) {
        attach[j] = {pid, frame_j};
        continue;
      }
      const auto& axes = dm.axes(j);
      pin::JointIndex id;
      const bool xyz = k == 3 && axes[0] == mr::Vec3(1, 0, 0) && axes[1] == mr::Vec3(0, 1, 0) &&
                       axes[2] == mr::Vec3(0, 0, 1);
      if (xyz) {
        id = built.addJoint(pid, pin::JointModelSpherical(), frame_j, s.joint_name(j));
      } else if (k == 1) {
        id =
            built.addJoint(pid, pin::JointModelRevoluteUnaligned(ToEigen(axes[0])), frame_j, s.joint_name(j));
      } else {
        std::fprintf(stderr, "joint %s: only ball joints (x, y, z) and hinges are mapped\n",
                     s.joint_name(j).c_str());
        std::exit(1);
      }
      attach[j] = {id, pin::SE3::Identity()};
    }
    for (int p = 0; p < s.num_points(); ++p) {
      auto [jid, placement] = attach[0];
      if (p > 0) {
        const int pj = p < s.num_joints() ? s.parent(p) : s.point_joint(p);
        const mr::Vec3 off = p < s.num_joints() ? s.offset(p) : s.end_site(p - s.num_joints()).offset;
        jid = attach[pj].first;
        placement = attach[pj].second * pin::SE3(Eigen::Matrix3d::Identity(), ToEigen(off));
      }
      out->frames.push_back(built.addFrame(pin::Frame(s.point_name(p), jid, placement, pin::OP_FRAME)));
    }
    if (built.nv != dm.num_dofs()) {
      std::fprintf(stderr, "the Pinocchio model has nv %d, the DOF map %d DOF\n", built.nv, dm.num_dofs());
      std::exit(1);
    }
  }

  // Largest difference between our DOF axes and Pinocchio's joint Jacobian
  // (world frame): the angular rows of rotational DOF, the linear rows of the
  // root translation (unless `rotations_only`: a free flyer's translation is
  // along its own axes).
  double AxesDifference(const mr::FkWorkspace& ws, const pin::Data::Matrix6x& jac,
                        bool rotations_only) const {
    double worst = 0.0;
    for (int c = 0; c < model.nv; ++c) {
      if (rotations_only && ws.dof_joint[c] < 0) continue;
      const Eigen::Vector3d col = ws.dof_joint[c] < 0 ? jac.col(c).head<3>() : jac.col(c).tail<3>();
      worst = std::max(worst, (col - ToEigen(ws.dof_axes[c])).norm());
    }
    return worst;
  }

  // Largest distance between our points and the model's frames at q.
  double PointDifference(const PinModel& m, const Eigen::VectorXd& config, const mr::FkWorkspace& ws) const {
    pin::Data data(m.model);
    pin::forwardKinematics(m.model, data, config);
    pin::updateFramePlacements(m.model, data);
    double worst = 0.0;
    for (int p = 0; p < s.num_points(); ++p) {
      worst = std::max(worst, (data.oMf[m.frames[p]].translation() - ToEigen(ws.positions[p])).norm());
    }
    return worst;
  }

  void Check() const {
    pin::Data data(model);
    mr::FkWorkspace ws(s);
    // Points.
    mr::PoseWithDofs(s, base_root(), base_rotations(), theta.data(), &ws);
    double worst = std::max(PointDifference(based, q, ws), PointDifference(posed, q_posed, ws));
    if (!(worst < 1e-12)) Disagree("the 38 point positions (m)", worst, 1e-12);
    // Tangent-space joint Jacobian: our axes at the evaluated pose.
    mr::ForwardKinematics(s, pose_root, pose.data(), &ws);
    mr::DofAxes(s, nullptr, &ws);
    pin::Data posed_data(posed.model);
    pin::computeJointJacobians(posed.model, posed_data, q_posed);
    pin::computeJointJacobians(model, data, q);
    const pin::Data::Matrix6x tangent = data.J;
    worst = std::max(AxesDifference(ws, tangent, false), AxesDifference(ws, posed_data.J, true));
    if (!(worst < 1e-9)) Disagree("the tangent-space joint Jacobian", worst, 1e-9);
    // Exact d/dtheta: the transport equals the product with dIntegrate, and
    // matches our axes with the right Jacobians.
    Eigen::MatrixXd d_integrate = Eigen::MatrixXd::Zero(model.nv, model.nv);
    pin::dIntegrate(model, q0, theta_v, d_integrate, pin::ARG1);
    const Eigen::MatrixXd product = tangent * d_integrate;
    pin::Data::Matrix6x exact = tangent;
    ExactFromTangent(model, q0, Eigen::VectorXd(-theta_v), exact);
    worst = (exact - product).cwiseAbs().maxCoeff();
    if (!(worst < 1e-12)) Disagree("dIntegrateTransport vs J * dIntegrate", worst, 1e-12);
    mr::PoseWithDofs(s, base_root(), base_rotations(), theta.data(), &ws);
    mr::DofAxes(s, theta.data(), &ws);
    worst = AxesDifference(ws, exact, false);
    if (!(worst < 1e-9)) Disagree("the exact joint Jacobian d/dtheta", worst, 1e-9);
    // Exact point Jacobians: the linear rows of the frame Jacobians read from
    // the exact joint Jacobian (getFrameJacobian places the frame itself).
    data.J = exact;
    const int nd = model.nv, np = s.num_points();
    std::vector<int> all(np);
    std::iota(all.begin(), all.end(), 0);
    std::vector<double> jac(static_cast<size_t>(3) * np * nd);
    mr::PointJacobian(s, base_root(), base_rotations(), theta.data(), all.data(), np, &ws, nullptr,
                      jac.data());
    pin::Data::Matrix6x frame_jac = pin::Data::Matrix6x::Zero(6, nd);
    worst = 0.0;
    for (int p = 0; p < np; ++p) {
      frame_jac.setZero();
      pin::getFrameJacobian(model, data, frames[p], pin::LOCAL_WORLD_ALIGNED, frame_jac);
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < nd; ++c) {
          worst = std::max(worst, std::abs(frame_jac(r, c) - jac[(static_cast<size_t>(3) * p + r) * nd + c]));
        }
      }
    }
    if (!(worst < 1e-9)) Disagree("the exact point Jacobians", worst, 1e-9);
  }
};

Fixture& F() {
  static Fixture f;
  return f;
}

// ---- FK of one pose (all 38 points) from the pose itself --------------------
// Ours from the pose's local rotations; Pinocchio (free-flyer model) from its
// configuration.
void BM_Ours_FkPose(benchmark::State& st) {
  auto& f = F();
  mr::FkWorkspace ws(f.s);
  for (auto _ : st) {
    mr::ForwardKinematics(f.s, f.pose_root, f.pose.data(), &ws);
    benchmark::DoNotOptimize(ws.positions.data());
  }
}
void BM_Pinocchio_FkPose(benchmark::State& st) {
  auto& f = F();
  pin::Data data(f.posed.model);
  for (auto _ : st) {
    pin::forwardKinematics(f.posed.model, data, f.q_posed);
    pin::updateFramePlacements(f.posed.model, data);
    benchmark::DoNotOptimize(data.oMf.data());
  }
}

// ---- FK from the base pose and the DOF vector theta -------------------------
// Ours: PoseWithDofs (one exp per DOF joint, then FK); Pinocchio: integrate,
// then FK.
void BM_Ours_FkDofs(benchmark::State& st) {
  auto& f = F();
  mr::FkWorkspace ws(f.s);
  for (auto _ : st) {
    mr::PoseWithDofs(f.s, f.base_root(), f.base_rotations(), f.theta.data(), &ws);
    benchmark::DoNotOptimize(ws.positions.data());
  }
}
void BM_Pinocchio_FkDofs(benchmark::State& st) {
  auto& f = F();
  pin::Data data(f.model);
  Eigen::VectorXd q(f.model.nq);
  for (auto _ : st) {
    pin::integrate(f.model, f.q0, f.theta_v, q);
    pin::forwardKinematics(f.model, data, q);
    pin::updateFramePlacements(f.model, data);
    benchmark::DoNotOptimize(data.oMf.data());
  }
}

// ---- FK + joint Jacobian in the tangent space of the evaluated pose ---------
// The world axis of every DOF at the pose: ours DofAxes with theta = nullptr,
// Pinocchio computeJointJacobians (free-flyer model).
void BM_Ours_JointJacobianTangent(benchmark::State& st) {
  auto& f = F();
  mr::FkWorkspace ws(f.s);
  for (auto _ : st) {
    mr::ForwardKinematics(f.s, f.pose_root, f.pose.data(), &ws);
    mr::DofAxes(f.s, nullptr, &ws);
    benchmark::DoNotOptimize(ws.dof_axes.data());
  }
}
void BM_Pinocchio_JointJacobianTangent(benchmark::State& st) {
  auto& f = F();
  pin::Data data(f.posed.model);
  for (auto _ : st) {
    pin::computeJointJacobians(f.posed.model, data, f.q_posed);
    benchmark::DoNotOptimize(data.J.data());
  }
}

// ---- FK + joint Jacobian, exact derivative with respect to theta -------------
// Ours: PoseWithDofs + DofAxes (with the right Jacobian of every increment);
// Pinocchio: integrate, computeJointJacobians, then the transport by
// dIntegrate/dv.
// Pinocchio's exact joint Jacobian d/dtheta, left in data->J; `q` and
// `minus_theta` are scratch.
void PinocchioExactJacobian(const Fixture& f, pin::Data* data, Eigen::VectorXd* q,
                            Eigen::VectorXd* minus_theta) {
  pin::integrate(f.model, f.q0, f.theta_v, *q);
  pin::computeJointJacobians(f.model, *data, *q);
  minus_theta->noalias() = -f.theta_v;
  ExactFromTangent(f.model, f.q0, *minus_theta, data->J);
}
void BM_Ours_JointJacobianExact(benchmark::State& st) {
  auto& f = F();
  mr::FkWorkspace ws(f.s);
  for (auto _ : st) {
    mr::PoseWithDofs(f.s, f.base_root(), f.base_rotations(), f.theta.data(), &ws);
    mr::DofAxes(f.s, f.theta.data(), &ws);
    benchmark::DoNotOptimize(ws.dof_axes.data());
  }
}
void BM_Pinocchio_JointJacobianExact(benchmark::State& st) {
  auto& f = F();
  pin::Data data(f.model);
  Eigen::VectorXd q(f.model.nq), minus_theta(f.model.nv);
  for (auto _ : st) {
    PinocchioExactJacobian(f, &data, &q, &minus_theta);
    benchmark::DoNotOptimize(data.J.data());
  }
}

// ---- FK + dense point Jacobian d p / d theta (exact) -------------------------
// 38 points (arg 0) or the 17 a 2D detector gives (arg 1). Ours: 3 x 40 per
// point, and its position; Pinocchio: the exact joint Jacobian as above, then
// getFrameJacobian (6 x 40, LOCAL_WORLD_ALIGNED) per point, which also places
// the point's frame (so no updateFramePlacements).
std::vector<int> Points(const Fixture& f, int which) {
  if (which == 1) return f.points17;
  std::vector<int> all(f.s.num_points());
  std::iota(all.begin(), all.end(), 0);
  return all;
}
void BM_Ours_PointJacobianExact(benchmark::State& st) {
  auto& f = F();
  const auto points = Points(f, static_cast<int>(st.range(0)));
  mr::FkWorkspace ws(f.s);
  const int nd = f.s.dof_map().num_dofs();
  std::vector<double> pos(points.size() * 3), jac(points.size() * 3 * nd);
  for (auto _ : st) {
    mr::PointJacobian(f.s, f.base_root(), f.base_rotations(), f.theta.data(), points.data(),
                      static_cast<int>(points.size()), &ws, pos.data(), jac.data());
    benchmark::DoNotOptimize(jac.data());
  }
  st.counters["points"] = static_cast<double>(points.size());
}
void BM_Pinocchio_PointJacobianExact(benchmark::State& st) {
  auto& f = F();
  const auto points = Points(f, static_cast<int>(st.range(0)));
  pin::Data data(f.model);
  Eigen::VectorXd q(f.model.nq), minus_theta(f.model.nv);
  std::vector<pin::Data::Matrix6x> jac(points.size(), pin::Data::Matrix6x::Zero(6, f.model.nv));
  for (auto _ : st) {
    PinocchioExactJacobian(f, &data, &q, &minus_theta);
    for (size_t i = 0; i < points.size(); ++i) {
      pin::getFrameJacobian(f.model, data, f.frames[points[i]], pin::LOCAL_WORLD_ALIGNED, jac[i]);
    }
    benchmark::DoNotOptimize(jac.data());
  }
  st.counters["points"] = static_cast<double>(points.size());
}

BENCHMARK(BM_Ours_FkPose);
BENCHMARK(BM_Pinocchio_FkPose);
BENCHMARK(BM_Ours_FkDofs);
BENCHMARK(BM_Pinocchio_FkDofs);
BENCHMARK(BM_Ours_JointJacobianTangent);
BENCHMARK(BM_Pinocchio_JointJacobianTangent);
BENCHMARK(BM_Ours_JointJacobianExact);
BENCHMARK(BM_Pinocchio_JointJacobianExact);
BENCHMARK(BM_Ours_PointJacobianExact)->Arg(0)->Arg(1);
BENCHMARK(BM_Pinocchio_PointJacobianExact)->Arg(0)->Arg(1);

}  // namespace

BENCHMARK_MAIN();
