// Rotation utilities: unit quaternions, rotation vectors, Euler channels.
//
// Conventions (fixed for the whole library, see docs/conventions.md):
//  * A quaternion is a unit `glm::dquat`. Outside the core (numpy arrays,
//    files) it is always stored in the order (w, x, y, z). GLM 0.9.9.8 keeps
//    (x, y, z, w) in memory, so convert only through `.w .x .y .z` (see
//    `QuatFromWxyz` / `QuatToWxyz`), never by index or pointer.
//  * A rotation vector is axis * angle, in radians, with the *full* angle.
//    `QuatExp(v)` is the unit quaternion of that rotation and `QuatLog` is its
//    inverse on the short arc: |QuatLog(q)| <= pi. The paper's `ln` is the
//    half-angle log of Shoemake; our `dist` (eq. 4) is therefore 4x the
//    paper's for the same rotations.
//  * Rotations act on column vectors: `Rotate(q, v) = q v q^-1`, and
//    `Compose(a, b) = a * b` applies b first, then a.
#pragma once

#include <cmath>
#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace motionrecon {

using Vec3 = glm::dvec3;
using Mat3 = glm::dmat3;
using Quat = glm::dquat;

// pi, the library's one definition.
inline constexpr double kPi = 3.14159265358979323846;

// Unit quaternion from four doubles stored (w, x, y, z).
inline Quat QuatFromWxyz(const double* wxyz) { return Quat(wxyz[0], wxyz[1], wxyz[2], wxyz[3]); }
// Writes q as (w, x, y, z).
inline void QuatToWxyz(const Quat& q, double* wxyz) {
  wxyz[0] = q.w;
  wxyz[1] = q.x;
  wxyz[2] = q.y;
  wxyz[3] = q.z;
}
inline Quat IdentityQuat() { return Quat(1.0, 0.0, 0.0, 0.0); }

// exp: rotation vector (radians, full angle) -> unit quaternion. Exact to
// round-off for every input, including |v| -> 0 (Taylor series) and |v| >= pi.
Quat QuatExp(const Vec3& v);

// log: unit quaternion -> rotation vector on the short arc, |result| <= pi.
// q and -q give the same result. At exactly pi the axis sign follows q's
// vector part. `q` must be (close to) unit; it is not normalised here.
Vec3 QuatLog(const Quat& q);

// q with w >= 0 (the same rotation as q, on the short-arc hemisphere).
Quat ShortArc(const Quat& q);

// Spherical linear interpolation from a (t = 0) to b (t = 1) along the short
// arc, computed as a * exp(t log(a^-1 b)) (accurate also for nearly equal
// rotations); the result is unit.
Quat Slerp(const Quat& a, const Quat& b, double t);

// a * b: the rotation that applies b, then a.
inline Quat Compose(const Quat& a, const Quat& b) { return a * b; }

// q v q^-1 for unit q.
inline Vec3 Rotate(const Quat& q, const Vec3& v) { return q * v; }

// Geodesic angle between two rotations, radians in [0, pi].
double AngleBetween(const Quat& a, const Quat& b);

// The right Jacobian of SO(3), Jr(phi): for a small delta,
//   exp(phi + delta) = exp(phi) * exp(Jr(phi) * delta) + O(|delta|^2).
// Used for the analytic forward-kinematics Jacobian at non-zero increments.
// Exact to round-off at phi = 0 (series).
Mat3 RightJacobian(const Vec3& phi);

// exp(v) together with the coefficients a = (1 - cos t) / t^2 and
// b = (t - sin t) / t^3 (t = |v|) of Jr(v) = I - a [v]x + b [v]x^2, from a
// single sine/cosine evaluation (series near t = 0). Inline (below): the
// forward kinematics runs it once per joint in its inner loop.
inline Quat QuatExp(const Vec3& v, double* jr_a, double* jr_b);

// Jr(phi) from its coefficients (see above); inline as well.
inline Mat3 RightJacobian(const Vec3& phi, double jr_a, double jr_b);

// The skew matrix [v]x with [v]x w = cross(v, w).
Mat3 Skew(const Vec3& v);

// ---- Euler-style channel sequences (as in BVH) ---------------------------
// `axes[i]` is 0, 1 or 2 for x, y, z. A sequence of n rotations means the
// matrix R = R_axes[0](angles[0]) * ... * R_axes[n-1](angles[n-1]), angles in
// radians (BVH lists channels in exactly this order).

// Rotation of an axis sequence (n = 0..3; repeated axes allowed).
Quat QuatFromAxisAngles(const int* axes, const double* angles, int n);

// Decomposes q into angles about the n given axes. For n = 3 the axes must be
// distinct (Tait-Bryan). Of the two angle triplets that give q, and of all
// their 2*pi shifts, returns the one closest to `previous` (pass nullptr for
// the canonical one: middle angle in [-pi/2, pi/2], others in [-pi, pi]).
// Keeping the previous frame's branch makes written channels continuous.
// For n < 3 the rotation must be representable by those axes: returns false
// (and leaves `angles` unspecified) if the residual rotation exceeds
// `tolerance` radians.
bool AxisAnglesFromQuat(const Quat& q, const int* axes, int n, const double* previous, double* angles,
                        double tolerance = 1e-9);

// ---- inline definitions ----------------------------------------------------

inline Quat QuatExp(const Vec3& v, double* jr_a, double* jr_b) {
  const double theta2 = glm::dot(v, v);
  if (theta2 < 1e-6) {
    *jr_a = 0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0;
    *jr_b = 1.0 / 6.0 - theta2 / 120.0 + theta2 * theta2 / 5040.0;
    return QuatExp(v);
  }
  const double theta = std::sqrt(theta2);
  const double s = std::sin(0.5 * theta), c = std::cos(0.5 * theta);
  // 1 - cos t = 2 s^2, sin t = 2 s c.
  *jr_a = 2.0 * s * s / theta2;
  *jr_b = (theta - 2.0 * s * c) / (theta2 * theta);
  const double k = s / theta;
  return Quat(c, k * v.x, k * v.y, k * v.z);
}

inline Mat3 RightJacobian(const Vec3& phi, double a, double b) {
  // I - a [phi]x + b [phi]x^2, with [phi]x^2 = phi phi^T - |phi|^2 I.
  const double d = 1.0 - b * glm::dot(phi, phi);
  const double x = phi.x, y = phi.y, z = phi.z;
  // Columns (GLM is column-major).
  return Mat3(Vec3(d + b * x * x, b * x * y - a * z, b * x * z + a * y),
              Vec3(b * x * y + a * z, d + b * y * y, b * y * z - a * x),
              Vec3(b * x * z - a * y, b * y * z + a * x, d + b * z * z));
}

}  // namespace motionrecon
