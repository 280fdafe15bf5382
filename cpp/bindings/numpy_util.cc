#include "numpy_util.h"

#include <algorithm>
#include <sstream>
#include <utility>

namespace motionrecon::bindings {

std::string ShapeText(const py::array& a) {
  std::ostringstream s;
  s << "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s << (i ? ", " : "") << a.shape(i);
  s << (a.ndim() == 1 ? ",)" : ")");
  return s.str();
}

namespace {

std::string Expected(std::initializer_list<py::ssize_t> shape, bool batch) {
  std::ostringstream s;
  s << "(";
  bool first = true;
  if (batch) s << "N", first = false;
  for (py::ssize_t d : shape) {
    s << (first ? "" : ", ");
    if (d < 0)
      s << "any";
    else
      s << d;
    first = false;
  }
  s << (shape.size() + batch == 1 ? ",)" : ")");
  return s.str();
}

bool Matches(const Array& a, std::initializer_list<py::ssize_t> shape, size_t skip) {
  if (static_cast<size_t>(a.ndim()) != shape.size() + skip) return false;
  size_t i = skip;
  for (py::ssize_t d : shape) {
    if (d >= 0 && a.shape(i) != d) return false;
    ++i;
  }
  return true;
}

// `expect` builds the description of what was expected, only on failure.
template <typename Expect>
Array Convert(const py::handle& obj, const char* name, Expect expect) {
  auto a = Array::ensure(obj);
  if (!a) {
    PyErr_Clear();
    throw ArgumentTypeError(
        std::string(name) + ": expected a float64 array " + expect() + ", got an object of type " +
        std::string(py::str(obj.get_type().attr("__name__"))) + " that numpy cannot convert to numbers");
  }
  return a;
}

void CheckFinite(const Array& a, const char* name) {
  const double* p = a.data();
  for (py::ssize_t i = 0; i < a.size(); ++i) {
    if (!std::isfinite(p[i])) {
      throw InvalidArgument(std::string(name) + ": element " + std::to_string(i) +
                            " (flat index) is not finite; remove NaN/inf values");
    }
  }
}

}  // namespace

Array AsArray(const py::handle& obj, const char* name, std::initializer_list<py::ssize_t> shape,
              const char* what, bool finite) {
  Array a =
      Convert(obj, name, [&] { return "of " + std::string(what) + " with shape " + Expected(shape, false); });
  if (!Matches(a, shape, 0)) {
    throw InvalidArgument(std::string(name) + ": expected " + std::string(what) + " with shape " +
                          Expected(shape, false) + ", got shape " + ShapeText(a));
  }
  if (finite) CheckFinite(a, name);
  return a;
}

Array AsAnyArray(const py::handle& obj, const char* name) {
  Array a = Convert(obj, name, [] { return std::string("of numbers"); });
  CheckFinite(a, name);
  return a;
}

Array AsMaybeBatched(const py::handle& obj, const char* name, std::initializer_list<py::ssize_t> shape,
                     const char* what, bool* batched) {
  Array a = Convert(obj, name, [&] {
    return "of " + std::string(what) + " with shape " + Expected(shape, false) + " or " +
           Expected(shape, true);
  });
  if (Matches(a, shape, 0)) {
    *batched = false;
  } else if (Matches(a, shape, 1)) {
    *batched = true;
  } else {
    throw InvalidArgument(std::string(name) + ": expected " + std::string(what) + " with shape " +
                          Expected(shape, false) + " or " + Expected(shape, true) + ", got shape " +
                          ShapeText(a));
  }
  CheckFinite(a, name);
  return a;
}

std::vector<Quat> ToQuats(const Array& a) {
  std::vector<Quat> q(a.size() / 4);
  for (size_t i = 0; i < q.size(); ++i) q[i] = QuatFromWxyz(a.data() + 4 * i);
  return q;
}

std::vector<Vec3> ToVec3s(const Array& a) {
  std::vector<Vec3> v(a.size() / 3);
  const double* p = a.data();
  for (size_t i = 0; i < v.size(); ++i) v[i] = Vec3(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
  return v;
}

Array DoublesToArray(const std::vector<double>& values, std::vector<py::ssize_t> shape) {
  Array out(std::move(shape));
  std::copy(values.begin(), values.end(), out.mutable_data());
  return out;
}

Array QuatsToArray(const Quat* q, size_t n, std::vector<py::ssize_t> shape) {
  Array out(shape);
  double* p = out.mutable_data();
  for (size_t i = 0; i < n; ++i) QuatToWxyz(q[i], p + 4 * i);
  return out;
}

Array Vec3sToArray(const Vec3* v, size_t n, std::vector<py::ssize_t> shape) {
  Array out(shape);
  double* p = out.mutable_data();
  for (size_t i = 0; i < n; ++i) {
    p[3 * i] = v[i].x;
    p[3 * i + 1] = v[i].y;
    p[3 * i + 2] = v[i].z;
  }
  return out;
}

}  // namespace motionrecon::bindings
