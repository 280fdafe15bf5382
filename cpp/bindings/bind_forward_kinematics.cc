// Bindings of forward_kinematics.h.
#include <pybind11/stl.h>

#include <cmath>
#include <cstring>

#include "motionrecon/forward_kinematics.h"
#include "motionrecon/point_targets.h"
#include "numpy_util.h"

namespace motionrecon::bindings {
namespace {

// A skeleton with its own FK workspace: reuse one per thread for repeated
// calls (it is not safe to share one between threads).
class Kinematics {
 public:
  explicit Kinematics(std::shared_ptr<Skeleton> s) : skeleton_(Checked(std::move(s))), ws_(*skeleton_) {}

  const std::shared_ptr<Skeleton>& skeleton() const { return skeleton_; }

  // (F, P, 3) or (P, 3) positions; with `orientations`, also (F, P, 4) or (P, 4)
  // world rotations (an End Site has its parent joint's).
  py::object Forward(const py::object& roots_obj, const py::object& rots_obj, bool orientations) {
    const py::ssize_t nj = skeleton_->num_joints(), np = skeleton_->num_points();
    bool batched_r = false, batched_q = false;
    Array r = AsMaybeBatched(roots_obj, "root_positions", {3}, "root positions in metres", &batched_r);
    Array q = AsMaybeBatched(rots_obj, "rotations", {nj, 4}, "unit quaternions (w, x, y, z)", &batched_q);
    if (batched_r != batched_q || (batched_r && r.shape(0) != q.shape(0))) {
      throw InvalidArgument(
          "root_positions " + ShapeText(r) + " and rotations " + ShapeText(q) +
          " must both be one pose ((3,), (J, 4)) or the same number of frames ((F, 3), (F, J, 4))");
    }
    const py::ssize_t nf = batched_r ? r.shape(0) : 1;
    Array out(batched_r ? std::vector<py::ssize_t>{nf, np, 3} : std::vector<py::ssize_t>{np, 3});
    double* o = out.mutable_data();
    Array rot_out(orientations
                      ? (batched_r ? std::vector<py::ssize_t>{nf, np, 4} : std::vector<py::ssize_t>{np, 4})
                      : std::vector<py::ssize_t>{0});
    double* ro = rot_out.mutable_data();
    const double* rp = r.data();
    const double* qp = q.data();
    auto run = [&](FkWorkspace& ws) {
      for (py::ssize_t f = 0; f < nf; ++f) {
        // Convert (and check) the frame's quaternions straight into the workspace.
        for (py::ssize_t j = 0; j < nj; ++j) ws.local_rotations[j] = QuatFromWxyz(qp + 4 * (f * nj + j));
        const std::string bad = NormaliseOrExplain(ws.local_rotations, f);
        if (!bad.empty()) return bad;
        ForwardKinematics(*skeleton_, Vec3(rp[3 * f], rp[3 * f + 1], rp[3 * f + 2]),
                          ws.local_rotations.data(), &ws);
        for (py::ssize_t p = 0; p < np; ++p) {
          o[(f * np + p) * 3] = ws.positions[p].x;
          o[(f * np + p) * 3 + 1] = ws.positions[p].y;
          o[(f * np + p) * 3 + 2] = ws.positions[p].z;
          if (orientations) QuatToWxyz(ws.global_rotations[skeleton_->point_joint(p)], ro + (f * np + p) * 4);
        }
      }
      return std::string();
    };
    std::string bad;
    if (nf >= 64) {
      // Long batches release the GIL, with a workspace of their own so that
      // other threads may use this object meanwhile. (For one pose releasing
      // the GIL costs more than the pose takes.)
      FkWorkspace local(*skeleton_);
      py::gil_scoped_release release;
      bad = run(local);
    } else {
      bad = run(ws_);
    }
    if (!bad.empty()) throw InvalidArgument(bad);
    if (orientations) return py::make_tuple(out, rot_out);
    return std::move(out);
  }

  // (3,) centre of mass of one pose.
  Array Com(const py::object& root_obj, const py::object& rots_obj) {
    Pose(root_obj, rots_obj, py::none());
    ForwardKinematics(*skeleton_, root_, rots_.data(), &ws_);
    const Vec3 c = CentreOfMass(*skeleton_, ws_);
    return Vec3sToArray(&c, 1, {3});
  }

  // (positions (n, 3), jacobian (n, 3, N)).
  py::tuple Jacobian(const py::object& root_obj, const py::object& rots_obj, const py::object& theta_obj,
                     const py::object& points_obj) {
    const int nd = skeleton_->dof_map().num_dofs();
    Pose(root_obj, rots_obj, theta_obj);
    std::vector<int> points = Points(points_obj);
    const py::ssize_t n = static_cast<py::ssize_t>(points.size());
    Array pos({n, py::ssize_t{3}});
    Array jac({n, py::ssize_t{3}, static_cast<py::ssize_t>(nd)});
    PointJacobian(*skeleton_, root_, rots_.data(), theta_.empty() ? nullptr : theta_.data(), points.data(),
                  static_cast<int>(n), &ws_, pos.mutable_data(), jac.mutable_data());
    return py::make_tuple(pos, jac);
  }

  // (N, 3) world axes of the DOF.
  Array Axes(const py::object& root_obj, const py::object& rots_obj, const py::object& theta_obj) {
    Pose(root_obj, rots_obj, theta_obj);
    const double* t = theta_.empty() ? nullptr : theta_.data();
    PoseWithDofs(*skeleton_, root_, rots_.data(), t, &ws_);
    DofAxes(*skeleton_, t, &ws_);
    return Vec3sToArray(ws_.dof_axes.data(), ws_.dof_axes.size(),
                        {static_cast<py::ssize_t>(ws_.dof_axes.size()), 3});
  }

  // (root (3,), rotations (J, 4)) of base (+) theta.
  py::tuple Apply(const py::object& root_obj, const py::object& rots_obj, const py::object& theta_obj) {
    Pose(root_obj, rots_obj, theta_obj);
    PoseWithDofs(*skeleton_, root_, rots_.data(), theta_.empty() ? nullptr : theta_.data(), &ws_);
    const auto& dm = skeleton_->dof_map();
    Vec3 root = root_;
    if (!theta_.empty() && dm.root_translation()) root += Vec3(theta_[0], theta_[1], theta_[2]);
    return py::make_tuple(
        Vec3sToArray(&root, 1, {3}),
        QuatsToArray(ws_.local_rotations.data(), ws_.local_rotations.size(), {skeleton_->num_joints(), 4}));
  }

 private:
  void Pose(const py::object& root_obj, const py::object& rots_obj, const py::object& theta_obj) {
    const py::ssize_t nj = skeleton_->num_joints();
    Array r = AsArray(root_obj, "base_root", {3}, "the base root position in metres");
    Array q = AsArray(rots_obj, "base_rotations", {nj, 4}, "base unit quaternions (w, x, y, z)");
    root_ = Vec3(r.data()[0], r.data()[1], r.data()[2]);
    rots_.resize(nj);
    for (py::ssize_t j = 0; j < nj; ++j) rots_[j] = QuatFromWxyz(q.data() + 4 * j);
    const std::string bad = NormaliseOrExplain(rots_);
    if (!bad.empty()) throw InvalidArgument(bad);
    theta_.clear();
    if (!theta_obj.is_none()) {
      Array t = AsArray(theta_obj, "theta", {skeleton_->dof_map().num_dofs()}, "the DOF vector");
      theta_.assign(t.data(), t.data() + t.size());
    }
  }

  static std::shared_ptr<Skeleton> Checked(std::shared_ptr<Skeleton> s) {
    if (!s) throw InvalidArgument("Kinematics: skeleton must not be None");
    return s;
  }

  std::vector<int> Points(const py::object& obj) const {
    std::vector<int> points;
    if (py::isinstance<py::str>(obj) || py::isinstance<py::bytes>(obj)) {
      throw ArgumentTypeError(
          "points: expected a list of point names or indices, got a single string; "
          "wrap it in a list");
    }
    if (obj.is_none()) {
      for (int p = 0; p < skeleton_->num_points(); ++p) points.push_back(p);
      return points;
    }
    for (const py::handle& item : obj) {
      if (py::isinstance<py::str>(item)) {
        points.push_back(skeleton_->PointIndex(item.cast<std::string>()));
      } else {
        if (!PyIndex_Check(item.ptr())) {
          throw ArgumentTypeError("points: expected point names or integer indices, got a " +
                                  std::string(py::str(item.get_type().attr("__name__"))));
        }
        const Py_ssize_t p = PyNumber_AsSsize_t(item.ptr(), nullptr);  // (huge values clamp)
        if (p == -1 && PyErr_Occurred()) {
          PyErr_Clear();
          throw ArgumentTypeError("points: an index that is no integer");
        }
        if (p < 0 || p >= skeleton_->num_points()) {
          throw InvalidArgument("points: index " + std::to_string(p) + " is outside 0.." +
                                std::to_string(skeleton_->num_points() - 1));
        }
        points.push_back(static_cast<int>(p));
      }
    }
    return points;
  }

  // Normalises near-unit quaternions; returns a message for the first that
  // is not (frame `frame`), or "" if all are fine.
  std::string NormaliseOrExplain(std::vector<Quat>& q, py::ssize_t frame = 0) const {
    for (size_t j = 0; j < q.size(); ++j) {
      double n;
      if (!NearUnit(q[j], &n)) {
        return "rotations: quaternion of frame " + std::to_string(frame) + ", joint '" +
               skeleton_->joint_name(j) + "' has norm " + std::to_string(n) +
               "; pass unit quaternions (w, x, y, z)";
      }
      q[j] /= n;
    }
    return "";
  }

  std::shared_ptr<Skeleton> skeleton_;
  FkWorkspace ws_;
  Vec3 root_{0.0};
  std::vector<Quat> rots_;
  std::vector<double> theta_;
};

}  // namespace

void BindForwardKinematics(py::module_& m) {
  py::class_<Kinematics>(m, "Kinematics", R"doc(
Forward kinematics and its analytic Jacobian for one skeleton, with a reusable
workspace (create one per thread). Points are the skeleton's joints followed by
its End Sites (Skeleton.point_names).)doc")
      .def(py::init<std::shared_ptr<Skeleton>>(), py::arg("skeleton").none(false))
      .def_property_readonly("skeleton", &Kinematics::skeleton)
      .def("forward", &Kinematics::Forward, py::arg("root_positions"), py::arg("rotations"),
           py::arg("orientations") = false,
           "World positions (metres) of all points: (P, 3) for one pose (root (3,), rotations (J, 4)) "
           "or (F, P, 3) for F poses. With orientations=True returns (positions, world rotations "
           "(P, 4) or (F, P, 4), (w, x, y, z)); an End Site has its parent joint's rotation.")
      .def("jacobian", &Kinematics::Jacobian, py::arg("base_root"), py::arg("base_rotations"),
           py::arg("theta") = py::none(), py::arg("points") = py::none(),
           "Positions (n, 3) and Jacobian (n, 3, N) of the points (names or indices; all if None) "
           "at base (+) theta with respect to the DOF vector theta (None = zeros).")
      .def("dof_axes", &Kinematics::Axes, py::arg("base_root"), py::arg("base_rotations"),
           py::arg("theta") = py::none(), "World axis of every DOF (N, 3) at base (+) theta.")
      .def("centre_of_mass", &Kinematics::Com, py::arg("root_position"), py::arg("rotations"),
           "(3,) centre of mass (metres) of one pose from the skeleton's segment masses.")
      .def("apply_dofs", &Kinematics::Apply, py::arg("base_root"), py::arg("base_rotations"),
           py::arg("theta"), "The pose base (+) theta: (root (3,), rotations (J, 4)).");
  m.def(
      "forward_kinematics_motion",
      [](const Motion& motion) {
        const py::ssize_t nf = motion.num_frames(), np = motion.skeleton().num_points();
        Array out({nf, np, py::ssize_t{3}});
        double* o = out.mutable_data();
        {
          py::gil_scoped_release release;
          ForwardKinematicsMotion(motion, o);
        }
        return out;
      },
      py::arg("motion"), "(F, P, 3) world positions of all points of every frame, metres.");
  m.def(
      "centre_of_mass_motion",
      [](const Motion& motion) {
        const py::ssize_t nf = motion.num_frames();
        Array out({nf, py::ssize_t{3}});
        double* o = out.mutable_data();
        {
          py::gil_scoped_release release;
          CentreOfMassMotion(motion, o);
        }
        return out;
      },
      py::arg("motion"), "(F, 3) centre of mass of every frame, metres (needs segment masses).");
  m.def(
      "solve_point_targets",
      [](const Motion& motion, const py::object& frames_obj, const py::object& points_obj,
         const py::object& targets_obj, const py::object& dofs_obj, int iterations, double damping) {
        Array f = AsArray(frames_obj, "frames", {-1}, "motion frame of each target");
        Array p = AsArray(points_obj, "points", {f.shape(0)}, "skeleton point of each target");
        Array x = AsArray(targets_obj, "targets", {f.shape(0), 3}, "world target positions in metres");
        Array d = AsArray(dofs_obj, "dofs", {-1}, "indices of the DOF the IK may change");
        std::vector<PointTarget> targets(f.shape(0));
        for (py::ssize_t t = 0; t < f.shape(0); ++t) {
          const double fr = f.data()[t], pt = p.data()[t];
          if (fr != std::floor(fr) || pt != std::floor(pt))
            throw InvalidArgument("frames and points must be integers");
          targets[t].frame = static_cast<int>(fr);
          targets[t].point = static_cast<int>(pt);
          targets[t].target = Vec3(x.data()[3 * t], x.data()[3 * t + 1], x.data()[3 * t + 2]);
        }
        std::vector<int> dofs(d.shape(0));
        for (py::ssize_t k = 0; k < d.shape(0); ++k) dofs[k] = static_cast<int>(d.data()[k]);
        std::vector<double> out;
        {
          py::gil_scoped_release release;
          out = SolvePointTargets(motion, targets, dofs, iterations, damping);
        }
        Array result({f.shape(0), d.shape(0)});
        if (!out.empty()) std::memcpy(result.mutable_data(), out.data(), out.size() * sizeof(double));
        return result;
      },
      py::arg("motion"), py::arg("frames"), py::arg("points"), py::arg("targets"), py::arg("dofs"),
      py::arg("iterations") = 3, py::arg("damping") = 1e-4,
      "Damped least-squares IK per target (frame, point, world position): the change (T, len(dofs)) of the "
      "given DOF that puts each point on its target (point_targets.h).");
}

}  // namespace motionrecon::bindings
