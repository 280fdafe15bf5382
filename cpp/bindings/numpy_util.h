// Shared helpers of the bindings: numpy arrays in and out with named errors,
// enum options as strings, options objects built from keyword arguments.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <initializer_list>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "motionrecon/rotation.h"
#include "motionrecon/status.h"

namespace motionrecon::bindings {

namespace py = pybind11;

// An argument of the wrong Python type. The module turns it into
// motionrecon.errors.ArgumentTypeError, an InvalidArgumentError that is also a
// TypeError; every other error of the bindings is an InvalidArgument, so that
// Python sees only motionrecon's own errors.
class ArgumentTypeError : public InvalidArgument {
 public:
  using InvalidArgument::InvalidArgument;
};

// C-contiguous float64: any numeric dtype and any strides are converted
// (copied) first, so a strided view can never be read as if it were dense.
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// An enum option's names. Parse throws ValueError "<owner>.<field>: '<value>' is not one of ...".
template <typename E>
struct Names {
  const char* owner;
  std::vector<std::pair<const char*, E>> items;
  E Parse(const std::string& field, const std::string& value) const {
    std::string allowed;
    for (const auto& [n, e] : items) {
      if (value == n) return e;
      allowed += (allowed.empty() ? "" : ", ") + std::string("'") + n + "'";
    }
    throw InvalidArgument(std::string(owner) + "." + field + ": '" + value + "' is not one of " + allowed);
  }
  std::string Name(E e) const {
    for (const auto& [n, v] : items) {
      if (v == e) return n;
    }
    return "?";
  }
};

// A default options object with the fields named by `kwargs` set through its Python
// attributes (so each field's own checks apply); TypeError for an unknown name.
template <typename T>
std::unique_ptr<T> OptionsFromKwargs(const py::kwargs& kwargs, const char* type_name) {
  auto o = std::make_unique<T>();
  py::object self = py::cast(o.get(), py::return_value_policy::reference);
  for (const auto& [key, value] : kwargs) {
    const std::string k = py::str(key);
    if (!py::hasattr(self, k.c_str()) || k.rfind("_", 0) == 0) {
      throw ArgumentTypeError(std::string(type_name) + ": unknown option '" + k + "'");
    }
    self.attr(k.c_str()) = value;
  }
  return o;
}

std::string ShapeText(const py::array& a);

// `obj` as a float64 C array whose shape matches `shape` (-1 = any size).
// Throws ValueError "<name>: expected <what> with shape (...) , got ..." on
// a wrong shape or a non-numeric input, and on NaN/inf when `finite`.
Array AsArray(const py::handle& obj, const char* name, std::initializer_list<py::ssize_t> shape,
              const char* what, bool finite = true);

// `obj` as a float64 C array of any shape; NaN/inf rejected.
Array AsAnyArray(const py::handle& obj, const char* name);

// Whether q is within 1e-4 of unit length (the tolerance of every binding
// that takes quaternions); `norm` receives its length.
inline bool NearUnit(const Quat& q, double* norm) {
  *norm = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return std::isfinite(*norm) && std::abs(*norm - 1.0) <= 1e-4;
}

// Like AsArray but accepts either `shape` or `shape` with one leading batch
// axis; `batched` tells which was given.
Array AsMaybeBatched(const py::handle& obj, const char* name, std::initializer_list<py::ssize_t> shape,
                     const char* what, bool* batched);

// Unit quaternions from a (..., 4) array stored (w, x, y, z).
std::vector<Quat> ToQuats(const Array& a);
std::vector<Vec3> ToVec3s(const Array& a);

// New numpy arrays with the given shape, filled from the data.
Array QuatsToArray(const Quat* q, size_t n, std::vector<py::ssize_t> shape);
Array Vec3sToArray(const Vec3* v, size_t n, std::vector<py::ssize_t> shape);
// (values.size() must be the shape's product.)
Array DoublesToArray(const std::vector<double>& values, std::vector<py::ssize_t> shape);

}  // namespace motionrecon::bindings
