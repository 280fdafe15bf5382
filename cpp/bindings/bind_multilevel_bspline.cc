// Bindings of multilevel_bspline.h and displacement_map.h.
#include <pybind11/stl.h>

#include <cmath>

#include "motionrecon/displacement_map.h"
#include "motionrecon/multilevel_bspline.h"
#include "numpy_util.h"

namespace motionrecon::bindings {
namespace {

MultilevelBSpline::Method ParseMethod(const std::string& m) {
  if (m == "least_squares") return MultilevelBSpline::Method::kLeastSquares;
  if (m == "ba") return MultilevelBSpline::Method::kBsplineApproximation;
  throw InvalidArgument("method must be 'least_squares' or 'ba', got '" + m + "'");
}

}  // namespace

void BindMultilevelBSpline(py::module_& m) {
  py::class_<MultilevelBSpline>(m, "MultilevelBSpline", R"doc(
Multilevel B-spline approximation of vector-valued samples over time (paper 5.4;
Lee, Wolberg & Shin 1997). Build with MultilevelBSpline.fit(...).)doc")
      .def_static(
          "fit",
          [](const py::object& times_obj, const py::object& values_obj, double knot_spacing,
             const py::object& weights_obj, const std::string& method, const py::object& domain) {
            Array t = AsArray(times_obj, "times", {-1}, "sample times");
            const py::ssize_t k = t.shape(0);
            Array v = AsArray(values_obj, "values", {k, -1}, "sample values (NaN = missing)", false);
            std::vector<double> w;
            if (!weights_obj.is_none()) {
              Array wa = AsArray(weights_obj, "weights", {k}, "sample weights >= 0");
              w.assign(wa.data(), wa.data() + k);
            }
            MultilevelBSpline::Options o;
            o.knot_spacing = knot_spacing;
            o.method = ParseMethod(method);
            if (!domain.is_none()) {
              const auto d = domain.cast<std::pair<double, double>>();
              o.start = d.first;
              o.end = d.second;
            }
            const int channels = static_cast<int>(v.shape(1));
            py::gil_scoped_release release;
            return MultilevelBSpline::Fit(t.data(), static_cast<int>(k), v.data(), channels,
                                          w.empty() ? nullptr : w.data(), o);
          },
          py::arg("times"), py::arg("values"), py::arg("knot_spacing"), py::arg("weights") = py::none(),
          py::arg("method") = "least_squares", py::arg("domain") = py::none(),
          "Fit samples: times (K,) sorted, values (K, C) (NaN = missing), knot_spacing in the unit of the "
          "times, weights (K,) >= 0, method 'least_squares' or 'ba' (Lee-Wolberg-Shin), domain (start, end) "
          "defaulting to the sample range.")
      .def_property_readonly("num_channels", &MultilevelBSpline::num_channels)
      .def_property_readonly("start", &MultilevelBSpline::start)
      .def_property_readonly("end", &MultilevelBSpline::end)
      .def_property_readonly("knot_spacing", &MultilevelBSpline::knot_spacing)
      .def_property_readonly("num_levels", &MultilevelBSpline::num_levels)
      .def_property_readonly(
          "control_points",
          [](const MultilevelBSpline& s) {
            Array out({static_cast<py::ssize_t>(s.num_control_points()),
                       static_cast<py::ssize_t>(s.num_channels())});
            std::copy(s.control_points().begin(), s.control_points().end(), out.mutable_data());
            return out;
          },
          "(intervals + 3, C); control point i sits at start + (i - 1) * knot_spacing")
      .def(
          "evaluate",
          [](const MultilevelBSpline& s, const py::object& times_obj, int derivatives) {
            Array t = AsArray(times_obj, "times", {-1}, "times inside [start, end]");
            if (derivatives < 0 || derivatives > 2) throw InvalidArgument("derivatives must be 0, 1 or 2");
            const py::ssize_t n = t.shape(0), c = s.num_channels();
            Array v({n, c}), d1({derivatives >= 1 ? n : 0, c}), d2({derivatives >= 2 ? n : 0, c});
            {
              py::gil_scoped_release release;
              s.Evaluate(t.data(), static_cast<int>(n), v.mutable_data(),
                         derivatives >= 1 ? d1.mutable_data() : nullptr,
                         derivatives >= 2 ? d2.mutable_data() : nullptr);
            }
            if (derivatives == 0) return py::object(v);
            if (derivatives == 1) return py::object(py::make_tuple(v, d1));
            return py::object(py::make_tuple(v, d1, d2));
          },
          py::arg("times"), py::arg("derivatives") = 0,
          "Values (n, C); with derivatives=1 or 2 also the first (and second) time derivatives.");

  m.def(
      "displacement",
      [](const Motion& x, const Motion& reference) {
        const Displacement d = DisplacementOf(x, reference);
        return py::make_tuple(
            Vec3sToArray(d.root.data(), d.root.size(), {d.num_frames, 3}),
            Vec3sToArray(d.rotations.data(), d.rotations.size(), {d.num_frames, d.num_joints, 3}));
      },
      py::arg("motion"), py::arg("reference"),
      "motion (-) reference (eq. 6): (root (F, 3) metres, rotations (F, J, 3) full-angle rotation "
      "vectors).");
  m.def(
      "add_displacement",
      [](const Motion& reference, const py::object& root_obj, const py::object& rot_obj) {
        const py::ssize_t nf = reference.num_frames(), nj = reference.num_joints();
        Displacement d;
        d.num_frames = static_cast<int>(nf);
        d.num_joints = static_cast<int>(nj);
        d.root = ToVec3s(AsArray(root_obj, "root", {nf, 3}, "root displacements in metres"));
        d.rotations = ToVec3s(AsArray(rot_obj, "rotations", {nf, nj, 3}, "rotation vectors (radians)"));
        return AddDisplacement(reference, d);
      },
      py::arg("reference"), py::arg("root"), py::arg("rotations"),
      "reference (+) d (eq. 7) as a new Motion.");
  m.def(
      "dof_displacement",
      [](const Motion& x, const Motion& reference) {
        const auto theta = DofDisplacementOf(x, reference);
        const py::ssize_t n = reference.skeleton().dof_map().num_dofs();
        Array out({static_cast<py::ssize_t>(reference.num_frames()), n});
        std::copy(theta.begin(), theta.end(), out.mutable_data());
        return out;
      },
      py::arg("motion"), py::arg("reference"),
      "motion (-) reference in the DOF coordinates of the reference's DOF map: (F, N).");
  m.def(
      "add_dof_displacement",
      [](const Motion& reference, const py::object& theta_obj) {
        const py::ssize_t n = reference.skeleton().dof_map().num_dofs();
        Array t = AsArray(theta_obj, "theta", {static_cast<py::ssize_t>(reference.num_frames()), n},
                          "DOF displacements");
        return AddDofDisplacement(reference, std::vector<double>(t.data(), t.data() + t.size()));
      },
      py::arg("reference"), py::arg("theta"), "reference (+) theta (F, N) as a new Motion.");
  m.def(
      "smooth_dof_displacement",
      [](const Motion& reference, const py::object& times_obj, const py::object& theta_obj,
         double knot_spacing, const py::object& weights_obj, const std::string& method) {
        Array t = AsArray(times_obj, "sample_times", {-1}, "sample times in seconds");
        const py::ssize_t n = reference.skeleton().dof_map().num_dofs();
        Array th =
            AsArray(theta_obj, "theta", {t.shape(0), n}, "DOF displacement samples (NaN = missing)", false);
        std::vector<double> w;
        if (!weights_obj.is_none()) {
          Array wa = AsArray(weights_obj, "weights", {t.shape(0)}, "sample weights >= 0");
          w.assign(wa.data(), wa.data() + wa.size());
        }
        MultilevelBSpline::Options o;
        o.knot_spacing = knot_spacing;
        o.method = ParseMethod(method);
        py::gil_scoped_release release;
        return SmoothDofDisplacement(reference, std::vector<double>(t.data(), t.data() + t.size()),
                                     std::vector<double>(th.data(), th.data() + th.size()), w, o);
      },
      py::arg("reference"), py::arg("sample_times"), py::arg("theta"), py::arg("knot_spacing"),
      py::arg("weights") = py::none(), py::arg("method") = "least_squares",
      "Eq. 8: fit the DOF displacement samples (K, N) at sample_times (seconds) with multilevel B-splines "
      "(knot_spacing in seconds) and return reference (+) d(t) at every reference frame.");
}

}  // namespace motionrecon::bindings
