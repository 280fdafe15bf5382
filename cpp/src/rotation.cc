#include "motionrecon/rotation.h"

#include <cmath>

namespace motionrecon {
namespace {

double& Component(Quat& q, int axis) { return axis == 0 ? q.x : (axis == 1 ? q.y : q.z); }
double Component(const Quat& q, int axis) { return axis == 0 ? q.x : (axis == 1 ? q.y : q.z); }

Quat AxisQuat(int axis, double angle) {
  Quat q(std::cos(0.5 * angle), 0.0, 0.0, 0.0);
  Component(q, axis) = std::sin(0.5 * angle);
  return q;
}

// a + 2 pi k closest to `target`.
double Unwrap(double a, double target) { return a + 2.0 * kPi * std::round((target - a) / (2.0 * kPi)); }

}  // namespace

Quat QuatExp(const Vec3& v) {
  const double theta2 = glm::dot(v, v);
  const double theta = std::sqrt(theta2);
  double w, s;  // s = sin(theta / 2) / theta
  if (theta < 1e-6) {
    w = 1.0 - theta2 / 8.0 + theta2 * theta2 / 384.0;
    s = 0.5 - theta2 / 48.0 + theta2 * theta2 / 3840.0;
  } else {
    w = std::cos(0.5 * theta);
    s = std::sin(0.5 * theta) / theta;
  }
  return Quat(w, s * v.x, s * v.y, s * v.z);
}

Quat ShortArc(const Quat& q) { return q.w < 0.0 ? -q : q; }

Vec3 QuatLog(const Quat& q_in) {
  const Quat q = ShortArc(q_in);
  const Vec3 u(q.x, q.y, q.z);
  const double s = std::sqrt(glm::dot(u, u));
  double factor;  // angle / s
  if (s < 1e-8 && q.w > 0.0) {
    // angle = 2 atan(s / w) = 2 (s / w) (1 - s^2 / (3 w^2) + ...)
    const double r2 = (s / q.w) * (s / q.w);
    factor = 2.0 / q.w * (1.0 - r2 / 3.0);
  } else if (s == 0.0) {
    return Vec3(0.0);  // zero quaternion: no rotation to report
  } else {
    factor = 2.0 * std::atan2(s, q.w) / s;
  }
  return factor * u;
}

Quat Slerp(const Quat& a, const Quat& b, double t) {
  // a * exp(t * log(a^-1 b)): the log picks the short arc and stays accurate
  // for nearly equal rotations, where acos-based formulas lose digits.
  const Quat step = QuatExp(t * QuatLog(glm::conjugate(a) * b));
  return glm::normalize(a * step);
}

double AngleBetween(const Quat& a, const Quat& b) { return glm::length(QuatLog(glm::conjugate(a) * b)); }

Mat3 Skew(const Vec3& v) {
  // GLM matrices are column-major: each Vec3 below is a column.
  return Mat3(Vec3(0.0, v.z, -v.y), Vec3(-v.z, 0.0, v.x), Vec3(v.y, -v.x, 0.0));
}

Mat3 RightJacobian(const Vec3& phi) {
  double a, b;
  QuatExp(phi, &a, &b);
  return RightJacobian(phi, a, b);
}

Quat QuatFromAxisAngles(const int* axes, const double* angles, int n) {
  Quat q = IdentityQuat();
  for (int i = 0; i < n; ++i) q = q * AxisQuat(axes[i], angles[i]);
  return q;
}

bool AxisAnglesFromQuat(const Quat& q_in, const int* axes, int n, const double* previous, double* angles,
                        double tolerance) {
  const Quat q = glm::normalize(q_in);
  if (n == 0) return AngleBetween(q, IdentityQuat()) <= tolerance;
  if (n == 1) {
    const Quat s = ShortArc(q);
    double a = 2.0 * std::atan2(Component(s, axes[0]), s.w);
    if (previous) a = Unwrap(a, previous[0]);
    angles[0] = a;
    return AngleBetween(q, AxisQuat(axes[0], a)) <= tolerance;
  }
  if (n == 2) {
    // q = Ri(a) Rj(b) iff its decomposition with the missing axis k appended,
    // Ri(a) Rj(b) Rk(c), has c = 0 on one of its two branches.
    if (axes[0] == axes[1]) return false;
    const int full[3] = {axes[0], axes[1], 3 - axes[0] - axes[1]};
    double a3[3];
    AxisAnglesFromQuat(q, full, 3, nullptr, a3, tolerance);
    if (std::abs(std::remainder(a3[2], 2.0 * kPi)) > 0.5 * kPi) {
      a3[0] += kPi;  // the other branch: (a + pi, pi - b, c + pi)
      a3[1] = kPi - a3[1];
    }
    angles[0] = previous ? Unwrap(a3[0], previous[0]) : std::remainder(a3[0], 2.0 * kPi);
    angles[1] = previous ? Unwrap(a3[1], previous[1]) : std::remainder(a3[1], 2.0 * kPi);
    return AngleBetween(q, QuatFromAxisAngles(axes, angles, 2)) <= tolerance;
  }
  if (n != 3) return false;
  const int i = axes[0], j = axes[1], k = axes[2];
  if (i == j || j == k || i == k) return false;
  // Parity +1 for the cyclic orders xyz, yzx, zxy.
  const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  const Mat3 m = glm::mat3_cast(q);
  auto r = [&m](int row, int col) { return m[col][row]; };  // GLM is column-major.
  // R = Ri(a) Rj(b) Rk(c):  R(i,k) = s sin b;  R(j,k) = -s sin a cos b;
  // R(k,k) = cos a cos b;  R(i,j) = -s cos b sin c;  R(i,i) = cos b cos c.
  const double cos_b = std::sqrt(r(i, i) * r(i, i) + r(i, j) * r(i, j));
  double cand[2][3];
  cand[0][1] = std::atan2(s * r(i, k), cos_b);
  if (cos_b > 1e-12) {
    // Near gimbal lock this angle is ill-conditioned but still valid: the
    // first angle below absorbs its error.
    cand[0][2] = std::atan2(-s * r(i, j), r(i, i));
  } else {
    // At gimbal lock only a combination of the outer angles is determined:
    // keep the previous third angle (or 0).
    cand[0][2] = previous ? previous[2] : 0.0;
  }
  // The first angle from what remains, so that the three reproduce q to
  // round-off even where the outer angles are ill-conditioned.
  const Quat rest =
      ShortArc(q * glm::conjugate(AxisQuat(k, cand[0][2])) * glm::conjugate(AxisQuat(j, cand[0][1])));
  cand[0][0] = 2.0 * std::atan2(Component(rest, i), rest.w);
  if (!previous) {
    for (int c = 0; c < 3; ++c) angles[c] = cand[0][c];
    return true;
  }
  // The second branch (a + pi, pi - b, c + pi) is the same rotation.
  cand[1][0] = cand[0][0] + kPi;
  cand[1][1] = kPi - cand[0][1];
  cand[1][2] = cand[0][2] + kPi;
  int best = 0;
  double best_cost = 0.0;
  for (int b = 0; b < 2; ++b) {
    double cost = 0.0;
    for (int c = 0; c < 3; ++c) {
      cand[b][c] = Unwrap(cand[b][c], previous[c]);
      cost += (cand[b][c] - previous[c]) * (cand[b][c] - previous[c]);
    }
    if (b == 0 || cost < best_cost) best = b, best_cost = cost;
  }
  for (int c = 0; c < 3; ++c) angles[c] = cand[best][c];
  return true;
}

}  // namespace motionrecon
