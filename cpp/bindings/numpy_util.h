// Shared helpers of the bindings: numpy arrays in and out with named errors.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <initializer_list>
#include <string>
#include <vector>

#include "motionrecon/rotation.h"

namespace motionrecon::bindings {

namespace py = pybind11;

// C-contiguous float64: any numeric dtype and any strides are converted
// (copied) first, so a strided view can never be read as if it were dense.
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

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
Array AsMaybeBatched(const py::handle& obj, const char* name,
                     std::initializer_list<py::ssize_t> shape, const char* what, bool* batched);

// Unit quaternions from a (..., 4) array stored (w, x, y, z).
std::vector<Quat> ToQuats(const Array& a);
std::vector<Vec3> ToVec3s(const Array& a);

// New numpy arrays with the given shape, filled from the data.
Array QuatsToArray(const Quat* q, size_t n, std::vector<py::ssize_t> shape);
Array Vec3sToArray(const Vec3* v, size_t n, std::vector<py::ssize_t> shape);

}  // namespace motionrecon::bindings
