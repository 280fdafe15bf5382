// The pybind11 module motionrecon._core: one Bind* function per public header.
#include <pybind11/pybind11.h>

#include "motionrecon/status.h"
#include "numpy_util.h"

namespace py = pybind11;

namespace motionrecon::bindings {
void BindRotation(py::module_& m);
void BindSkeleton(py::module_& m);
void BindMotion(py::module_& m);
void BindBvh(py::module_& m);
void BindForwardKinematics(py::module_& m);
void BindPoseSolver(py::module_& m);
void BindClipSolver(py::module_& m);
void BindMultilevelBSpline(py::module_& m);
}  // namespace motionrecon::bindings

PYBIND11_MODULE(_core, m) {
  m.doc() = "motionrecon C++ core (use the motionrecon package, not this module directly)";
  // Library errors become the Python exceptions of motionrecon.errors (all
  // ValueError subclasses; ArgumentTypeError is a TypeError too); FileFormatError
  // keeps the path and line.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const motionrecon::FileFormatError& e) {
      py::object cls = py::module_::import("motionrecon.errors").attr("FileFormatError");
      py::object exc = cls(e.what(), e.path(), e.line());
      PyErr_SetObject(cls.ptr(), exc.ptr());
    } catch (const motionrecon::bindings::ArgumentTypeError& e) {
      py::object cls = py::module_::import("motionrecon.errors").attr("ArgumentTypeError");
      PyErr_SetString(cls.ptr(), e.what());
    } catch (const motionrecon::Error& e) {
      py::object cls = py::module_::import("motionrecon.errors").attr("InvalidArgumentError");
      PyErr_SetString(cls.ptr(), e.what());
    }
  });
  motionrecon::bindings::BindRotation(m);
  motionrecon::bindings::BindSkeleton(m);
  motionrecon::bindings::BindMotion(m);
  motionrecon::bindings::BindBvh(m);
  motionrecon::bindings::BindForwardKinematics(m);
  motionrecon::bindings::BindPoseSolver(m);
  motionrecon::bindings::BindClipSolver(m);
  motionrecon::bindings::BindMultilevelBSpline(m);
}
