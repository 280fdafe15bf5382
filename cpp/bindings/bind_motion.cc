// Bindings of motion.h.
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "motionrecon/motion.h"
#include "numpy_util.h"

namespace motionrecon::bindings {
namespace {

std::shared_ptr<Skeleton> Mutable(const SkeletonPtr& s) { return std::const_pointer_cast<Skeleton>(s); }

// The per-joint times of poses (N, J) compared with the motion mo, checked (shifted_angles and
// shifted_prior_costs).
std::vector<double> PoseTimes(const char* who, const Motion& mo, const Motion& poses,
                              const py::object& times) {
  if (poses.num_joints() != mo.num_joints()) {
    throw InvalidArgument(std::string(who) + ": poses have " + std::to_string(poses.num_joints()) +
                          " joints, the motion " + std::to_string(mo.num_joints()));
  }
  Array t =
      AsArray(times, "times", {poses.num_frames(), mo.num_joints()}, "seconds per pose frame and joint");
  return std::vector<double>(t.data(), t.data() + t.size());
}

}  // namespace

void BindMotion(py::module_& m) {
  py::class_<Motion>(m, "Motion", R"doc(
A skeleton sampled at a uniform rate: frame f is at f * frame_time seconds.
root_positions (F, 3) are metres in the world frame (Y up); rotations
(F, J, 4) are local joint rotations, unit quaternions (w, x, y, z).
A Motion is immutable: the array properties return copies.)doc")
      .def(py::init([](std::shared_ptr<Skeleton> skeleton, double frame_time, const py::object& roots,
                       const py::object& rotations) {
             if (!skeleton) throw InvalidArgument("skeleton must not be None");
             const py::ssize_t j = skeleton->num_joints();
             Array r = AsArray(roots, "root_positions", {-1, 3}, "root positions in metres");
             Array q = AsArray(rotations, "rotations", {r.shape(0), j, 4},
                               "unit quaternions (w, x, y, z) per frame and joint");
             return Motion(skeleton, frame_time, ToVec3s(r), ToQuats(q));
           }),
           py::arg("skeleton"), py::arg("frame_time"), py::arg("root_positions"), py::arg("rotations"))
      .def_property_readonly("skeleton", [](const Motion& mo) { return Mutable(mo.skeleton_ptr()); })
      .def_property_readonly("frame_time", &Motion::frame_time, "Seconds between frames (exactly as read).")
      .def_property_readonly("fps", &Motion::fps, "1 / frame_time.")
      .def_property_readonly("num_frames", &Motion::num_frames)
      .def_property_readonly("num_joints", &Motion::num_joints)
      .def_property_readonly("duration", &Motion::duration, "Time of the last frame, seconds.")
      .def_property_readonly(
          "root_positions",
          [](const Motion& mo) {
            return Vec3sToArray(mo.root_positions().data(), mo.num_frames(), {mo.num_frames(), 3});
          },
          "(F, 3) root positions, metres (a copy).")
      .def_property_readonly(
          "rotations",
          [](const Motion& mo) {
            return QuatsToArray(mo.rotations().data(), mo.rotations().size(),
                                {mo.num_frames(), mo.num_joints(), 4});
          },
          "(F, J, 4) local rotations (w, x, y, z) (a copy).")
      .def("slice", &Motion::Slice, py::arg("begin"), py::arg("end"),
           "Frames [begin, end) as a new motion with the same frame time.")
      .def(
          "sample",
          [](const Motion& mo, const py::object& times_obj) {
            Array t = AsArray(times_obj, "times", {-1}, "times in seconds");
            std::vector<double> times(t.data(), t.data() + t.size());
            Motion s = [&] {
              py::gil_scoped_release release;
              return mo.SampleAt(times, mo.frame_time());
            }();
            const py::ssize_t n = s.num_frames();
            return py::make_tuple(
                Vec3sToArray(s.root_positions().data(), n, {n, 3}),
                QuatsToArray(s.rotations().data(), s.rotations().size(), {n, s.num_joints(), 4}));
          },
          py::arg("times"),
          "Poses at arbitrary times in [0, duration] (seconds): returns (root_positions (T, 3), "
          "rotations (T, J, 4)); rotations by short-arc slerp, positions linearly.")
      .def(
          "sample_per_joint",
          [](const Motion& mo, const py::object& times_obj, double frame_time) {
            Array t =
                AsArray(times_obj, "times", {-1, mo.num_joints()}, "seconds per output frame and joint");
            std::vector<double> times(t.data(), t.data() + t.size());
            py::gil_scoped_release release;
            return mo.SamplePerJoint(times, frame_time);
          },
          py::arg("times"), py::arg("frame_time"),
          "Poses where every joint has its own time (a timewarp): times (N, J) in seconds; joint j of "
          "frame i at times[i, j] (short-arc slerp), the root position at the root joint's time. "
          "Returns a Motion with the given frame time.")
      .def(
          "shifted_angles",
          [](const Motion& mo, const Motion& poses, const py::object& times_obj, int max_shift,
             int num_threads, double shift_step) {
            const std::vector<double> times = PoseTimes("shifted_angles", mo, poses, times_obj);
            std::vector<double> angles = [&] {
              py::gil_scoped_release release;
              return mo.ShiftedAngles(poses.rotations(), times, max_shift, num_threads, shift_step);
            }();
            return DoublesToArray(angles, {2 * max_shift + 1, poses.num_frames(), mo.num_joints()});
          },
          py::arg("poses"), py::arg("times"), py::arg("max_shift"), py::arg("num_threads") = 1,
          py::arg("shift_step") = 0.0,
          "(2 max_shift + 1, N, J): the full angle (radians) between joint j of poses' frame i and this "
          "motion's joint j at times[i, j] + s * shift_step (0: frame_time; clamped to the clip, sampled as "
          "sample_per_joint), s = -max_shift .. max_shift; num_threads 0: every core.")
      .def(
          "shifted_prior_costs",
          [](const Motion& mo, const Motion& poses, const py::object& times_obj, int max_shift,
             const std::vector<int>& groups, int num_groups, double robust_angle, int num_threads,
             double shift_step) {
            const std::vector<double> times = PoseTimes("shifted_prior_costs", mo, poses, times_obj);
            std::vector<double> costs = [&] {
              py::gil_scoped_release release;
              return mo.ShiftedPriorCosts(poses.rotations(), times, max_shift, groups, num_groups,
                                          robust_angle, num_threads, shift_step);
            }();
            return DoublesToArray(costs, {num_groups, 2 * max_shift + 1, poses.num_frames()});
          },
          py::arg("poses"), py::arg("times"), py::arg("max_shift"), py::arg("groups"), py::arg("num_groups"),
          py::arg("robust_angle"), py::arg("num_threads") = 1, py::arg("shift_step") = 0.0,
          "(num_groups, 2 max_shift + 1, N): per group g, shift s and pose frame i, the sum over the "
          "joints j with groups[j] == g of the Huber (a^2 up to robust_angle, 2 c a - c^2 beyond; "
          "robust_angle 0: a^2) of shifted_angles' angle a; groups[j] = -1 leaves joint j out. The "
          "timewarp refinement's prior cost of every shift at once.")
      .def(
          "resample",
          [](const Motion& mo, double fps) {
            py::gil_scoped_release release;
            return mo.Resample(fps);
          },
          py::arg("fps"), "The motion at another frame rate over [0, duration].")
      .def(
          "with_skeleton", [](const Motion& mo, std::shared_ptr<Skeleton> s) { return mo.WithSkeleton(s); },
          py::arg("skeleton"), "The same frames on a skeleton of the same topology.")
      .def("__len__", &Motion::num_frames)
      .def("__repr__", [](const Motion& mo) {
        return "<motionrecon.Motion " + std::to_string(mo.num_frames()) + " frames at " +
               std::to_string(mo.fps()) + " fps, " + std::to_string(mo.num_joints()) + " joints>";
      });
  m.def(
      "best_state_paths",
      [](const py::object& cost_obj, const py::object& allowed_obj, const py::object& steps_obj,
         const py::object& trans_obj) {
        Array cost = AsArray(cost_obj, "cost", {-1, -1, -1}, "costs per problem, state and frame", false);
        const auto g = static_cast<int>(cost.shape(0)), s = static_cast<int>(cost.shape(1)),
                   f = static_cast<int>(cost.shape(2));
        Array steps = AsArray(steps_obj, "steps", {-1}, "state changes per step");
        const auto nt = static_cast<py::ssize_t>(steps.shape(0));
        Array trans = AsArray(trans_obj, "trans", {nt}, "a cost per step");
        Array allowed = AsArray(allowed_obj, "allowed", {g, f, nt}, "which steps each frame may take");
        std::vector<double> c(cost.data(), cost.data() + cost.size());
        for (double v : c) {
          if (std::isnan(v) || v == -std::numeric_limits<double>::infinity())
            throw InvalidArgument("best_state_paths: cost holds NaN or -inf (+inf: a state that is out)");
        }
        std::vector<char> ok(allowed.size());
        for (py::ssize_t i = 0; i < allowed.size(); ++i) ok[i] = allowed.data()[i] != 0.0;
        std::vector<int> st(nt);
        for (py::ssize_t t = 0; t < nt; ++t) {
          const double v = steps.data()[t];
          if (!(std::abs(v) <= 1e9) || v != std::floor(v))
            throw InvalidArgument("best_state_paths: steps must be whole numbers (within +-1e9)");
          st[t] = static_cast<int>(v);
        }
        std::vector<double> tr(trans.data(), trans.data() + nt);
        std::vector<int> path = [&] {
          py::gil_scoped_release release;
          return BestStatePaths(c, g, s, f, ok, st, tr);
        }();
        py::array_t<int64_t> out({static_cast<py::ssize_t>(g), static_cast<py::ssize_t>(f)});
        std::copy(path.begin(), path.end(), out.mutable_data());
        return out;
      },
      py::arg("cost"), py::arg("allowed"), py::arg("steps"), py::arg("trans"),
      "(G, F) int: the least-cost state path of each of G problems (a Viterbi pass): cost (G, S, F) per "
      "state and frame (inf: out), from frame k - 1 to k a path moves by steps[t] states at trans[t] "
      "where allowed[g, k, t]; ties to the first step and the lowest state.");
}

}  // namespace motionrecon::bindings
