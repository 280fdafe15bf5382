// Bindings of bvh.h.
#include <pybind11/stl.h>

#include "motionrecon/bvh.h"
#include "numpy_util.h"

namespace motionrecon::bindings {
namespace {

EulerBranch ParseBranch(const std::string& s) {
  if (s == "continuous_root") return EulerBranch::kContinuousRoot;
  if (s == "continuous") return EulerBranch::kContinuous;
  if (s == "principal") return EulerBranch::kPrincipal;
  throw InvalidArgument("euler must be 'continuous_root', 'continuous' or 'principal', got '" + s + "'");
}

UpAxis ParseUpAxis(const std::string& s) {
  if (s == "auto") return UpAxis::kAuto;
  if (s == "y") return UpAxis::kY;
  if (s == "z") return UpAxis::kZ;
  throw InvalidArgument("up_axis must be 'auto', 'y' or 'z', got '" + s + "'");
}

}  // namespace

void BindBvh(py::module_& m) {
  m.attr("CMU_UNIT_METRES") = kCmuUnitMetres;
  m.def(
      "read_bvh",
      [](const std::string& path, double scale, const std::string& up_axis) {
        const UpAxis up = ParseUpAxis(up_axis);
        py::gil_scoped_release release;
        return ReadBvh(path, scale, up);
      },
      py::arg("path"), py::arg("scale") = kAutoScale, py::arg("up_axis") = "auto",
      "Read a BVH file; scale = metres per file unit, 0 to infer it; up_axis 'auto', 'y' or 'z'.");
  m.def(
      "parse_bvh",
      [](const std::string& text, const std::string& name, double scale, const std::string& up_axis) {
        const UpAxis up = ParseUpAxis(up_axis);
        py::gil_scoped_release release;
        return ParseBvh(text, name, scale, up);
      },
      py::arg("text"), py::arg("name") = "<string>", py::arg("scale") = kAutoScale,
      py::arg("up_axis") = "auto", "Parse BVH text; name is used in error messages.");
  m.def(
      "format_bvh",
      [](const Motion& motion, int decimals, const std::string& euler, double unit) {
        const EulerBranch b = ParseBranch(euler);
        py::gil_scoped_release release;
        return FormatBvh(motion, decimals, b, unit);
      },
      py::arg("motion"), py::arg("decimals") = 6, py::arg("euler") = "continuous_root",
      py::arg("unit") = 0.0);
  m.def(
      "write_bvh",
      [](const Motion& motion, const std::string& path, int decimals, const std::string& euler, double unit) {
        const EulerBranch b = ParseBranch(euler);
        py::gil_scoped_release release;
        WriteBvh(motion, path, decimals, b, unit);
      },
      py::arg("motion"), py::arg("path"), py::arg("decimals") = 6, py::arg("euler") = "continuous_root",
      py::arg("unit") = 0.0, "Write a BVH file atomically (a temporary file, then a rename).");
}

}  // namespace motionrecon::bindings
