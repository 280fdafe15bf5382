// Bindings of rotation.h: vectorised over any leading axes.
#include <algorithm>
#include <cmath>

#include "motionrecon/rotation.h"
#include "numpy_util.h"

namespace motionrecon::bindings {
namespace {

// Leading shape of an (..., k) array after checking its last axis.
std::vector<py::ssize_t> Leading(const Array& a, py::ssize_t k, const char* name) {
  if (a.ndim() < 1 || a.shape(a.ndim() - 1) != k) {
    throw InvalidArgument(std::string(name) + ": expected shape (..., " + std::to_string(k) + "), got " +
                          ShapeText(a));
  }
  return std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim() - 1);
}

std::vector<py::ssize_t> With(std::vector<py::ssize_t> s, py::ssize_t k) {
  s.push_back(k);
  return s;
}

void CheckUnit(const Quat& q, size_t i, const char* name) {
  double n;
  if (!NearUnit(q, &n)) {
    throw InvalidArgument(std::string(name) + ": quaternion " + std::to_string(i) + " has norm " +
                          std::to_string(n) + "; pass unit quaternions (w, x, y, z)");
  }
}

}  // namespace

void BindRotation(py::module_& m) {
  m.def(
      "quat_exp",
      [](const py::object& v_obj) {
        Array v = AsAnyArray(v_obj, "v");
        auto lead = Leading(v, 3, "v");
        const size_t n = v.size() / 3;
        Array out(With(lead, 4));
        for (size_t i = 0; i < n; ++i) {
          const double* p = v.data() + 3 * i;
          QuatToWxyz(QuatExp(Vec3(p[0], p[1], p[2])), out.mutable_data() + 4 * i);
        }
        return out;
      },
      py::arg("v"),
      "Rotation vectors (..., 3) (axis * full angle, radians) -> unit quaternions (..., 4) (w, x, y, z).");
  m.def(
      "quat_log",
      [](const py::object& q_obj) {
        Array q = AsAnyArray(q_obj, "q");
        auto lead = Leading(q, 4, "q");
        const size_t n = q.size() / 4;
        Array out(With(lead, 3));
        for (size_t i = 0; i < n; ++i) {
          const Quat qi = QuatFromWxyz(q.data() + 4 * i);
          CheckUnit(qi, i, "q");
          const Vec3 v = QuatLog(qi);
          double* o = out.mutable_data() + 3 * i;
          o[0] = v.x, o[1] = v.y, o[2] = v.z;
        }
        return out;
      },
      py::arg("q"),
      "Unit quaternions (..., 4) (w, x, y, z) -> rotation vectors (..., 3) on the short arc (|v| <= pi).");
  m.def(
      "quat_multiply",
      [](const py::object& a_obj, const py::object& b_obj) {
        Array a = AsAnyArray(a_obj, "a"), b = AsAnyArray(b_obj, "b");
        auto lead = Leading(a, 4, "a");
        if (Leading(b, 4, "b") != lead) throw InvalidArgument("a and b must have the same shape (..., 4)");
        Array out(With(lead, 4));
        for (py::ssize_t i = 0; i < a.size() / 4; ++i) {
          const Quat qa = QuatFromWxyz(a.data() + 4 * i), qb = QuatFromWxyz(b.data() + 4 * i);
          CheckUnit(qa, i, "a");
          CheckUnit(qb, i, "b");
          QuatToWxyz(Compose(qa, qb), out.mutable_data() + 4 * i);
        }
        return out;
      },
      py::arg("a"), py::arg("b"), "Hamilton products a * b (apply b, then a), shapes (..., 4).");
  m.def(
      "slerp",
      [](const py::object& a_obj, const py::object& b_obj, double t) {
        Array a = AsAnyArray(a_obj, "a"), b = AsAnyArray(b_obj, "b");
        auto lead = Leading(a, 4, "a");
        if (Leading(b, 4, "b") != lead) throw InvalidArgument("a and b must have the same shape (..., 4)");
        if (!std::isfinite(t)) throw InvalidArgument("t must be finite");
        Array out(With(lead, 4));
        for (py::ssize_t i = 0; i < a.size() / 4; ++i) {
          const Quat qa = QuatFromWxyz(a.data() + 4 * i), qb = QuatFromWxyz(b.data() + 4 * i);
          CheckUnit(qa, i, "a");
          CheckUnit(qb, i, "b");
          QuatToWxyz(Slerp(qa, qb, t), out.mutable_data() + 4 * i);
        }
        return out;
      },
      py::arg("a"), py::arg("b"), py::arg("t"),
      "Short-arc spherical interpolation from a (t = 0) to b (t = 1), shapes (..., 4) (w, x, y, z).");
  m.def(
      "quat_angle",
      [](const py::object& a_obj, const py::object& b_obj) {
        Array a = AsAnyArray(a_obj, "a"), b = AsAnyArray(b_obj, "b");
        auto lead = Leading(a, 4, "a");
        if (Leading(b, 4, "b") != lead) throw InvalidArgument("a and b must have the same shape (..., 4)");
        py::array_t<double> out(lead);
        for (py::ssize_t i = 0; i < a.size() / 4; ++i) {
          const Quat qa = QuatFromWxyz(a.data() + 4 * i), qb = QuatFromWxyz(b.data() + 4 * i);
          CheckUnit(qa, i, "a");
          CheckUnit(qb, i, "b");
          out.mutable_data()[i] = AngleBetween(qa, qb);
        }
        return out;
      },
      py::arg("a"), py::arg("b"),
      "Geodesic angle (radians, [0, pi]) between rotations a and b, shapes (..., 4).");
  m.def(
      "quat_rotate",
      [](const py::object& q_obj, const py::object& v_obj) {
        Array q = AsAnyArray(q_obj, "q"), v = AsAnyArray(v_obj, "v");
        auto lead = Leading(q, 4, "q");
        if (Leading(v, 3, "v") != lead) {
          throw InvalidArgument("q (..., 4) and v (..., 3) must have the same leading shape");
        }
        Array out(With(lead, 3));
        for (py::ssize_t i = 0; i < q.size() / 4; ++i) {
          const Quat qi = QuatFromWxyz(q.data() + 4 * i);
          CheckUnit(qi, i, "q");
          const Vec3 r = Rotate(qi, Vec3(v.data()[3 * i], v.data()[3 * i + 1], v.data()[3 * i + 2]));
          for (int k = 0; k < 3; ++k) out.mutable_data()[3 * i + k] = r[k];
        }
        return out;
      },
      py::arg("q"), py::arg("v"), "Vectors v (..., 3) rotated by unit quaternions q (..., 4) (w, x, y, z).");
  m.def(
      "quat_from_matrix",
      [](const py::object& m_obj) {
        Array a = AsAnyArray(m_obj, "m");
        if (a.ndim() < 2 || a.shape(a.ndim() - 1) != 3 || a.shape(a.ndim() - 2) != 3) {
          throw InvalidArgument("m: expected rotation matrices of shape (..., 3, 3), got " + ShapeText(a));
        }
        std::vector<py::ssize_t> lead(a.shape(), a.shape() + a.ndim() - 2);
        Array out(With(lead, 4));
        for (py::ssize_t i = 0; i < a.size() / 9; ++i) {
          const double* e = a.data() + 9 * i;  // row-major: e[3 * row + col]
          Mat3 r;
          for (int row = 0; row < 3; ++row) {
            for (int col = 0; col < 3; ++col) r[col][row] = e[3 * row + col];  // GLM: [column][row]
          }
          const Mat3 off = glm::transpose(r) * r - Mat3(1.0);
          double worst = std::abs(glm::determinant(r) - 1.0);
          for (int c = 0; c < 3; ++c) {
            for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(off[c][k]));
          }
          if (!(worst < 1e-6)) {
            throw InvalidArgument("m: matrix " + std::to_string(i) +
                                  " is not a rotation (orthonormal, determinant 1)");
          }
          const Quat q = ShortArc(glm::normalize(glm::quat_cast(r)));
          const double wxyz[4] = {q.w, q.x, q.y, q.z};
          std::copy(wxyz, wxyz + 4, out.mutable_data() + 4 * i);
        }
        return out;
      },
      py::arg("m"), "Unit quaternions (..., 4) (w, x, y, z), w >= 0, of rotation matrices m (..., 3, 3).");
}

}  // namespace motionrecon::bindings
