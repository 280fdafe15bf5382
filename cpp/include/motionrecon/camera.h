// The reduced camera of the paper (section 5.1) and its analytic Jacobians.
//
// Per frame the camera is c = (r, gamma): `r` is a rotation vector (radians,
// full angle) with R = exp(r) rotating world directions into the camera
// frame (x right, y up, looking along -z: OpenGL convention, matching image
// u right, v up), and gamma = distance to the root / focal length. The camera
// looks at the root, so the root projects to `root_image` (the root's 2D
// feature, or two extra unknowns when that feature is missing). A point at
// root-relative world position p (metres) projects to
//   c = R p,   s = gamma - c_z / f,   u = root_image + c_xy / s,
// with a clip-wide focal length f in normalised image units (docs/conventions.md: the
// longer image side spans [-1, 1]). f = infinity is weak perspective,
// u = root_image + c_xy / gamma. A point is in front of the camera iff s > 0.
#pragma once

#include <cmath>
#include <limits>

#include "motionrecon/rotation.h"

namespace motionrecon {

using Vec2 = glm::dvec2;

constexpr double kWeakPerspective = std::numeric_limits<double>::infinity();

// f <-> 1/f, weak perspective <-> 0 (the form in which a solve estimates f).
inline double InverseToFocal(double inverse) { return inverse == 0.0 ? kWeakPerspective : 1.0 / inverse; }
inline double FocalToInverse(double focal) { return std::isinf(focal) ? 0.0 : 1.0 / focal; }

struct Camera {
  Vec3 rotation{0.0};    // r: world -> camera, rotation vector (radians)
  double gamma = 1.0;    // distance / focal length (> 0)
  Vec2 root_image{0.0};  // image position of the root (normalised units)
};

// Jacobians of one projection, row-major 2 x k arrays.
struct ProjectionJacobians {
  double d_point[2][3];       // du / dp (p: root-relative world position)
  double d_rotation[2][3];    // du / dr
  double d_gamma[2];          // du / dgamma
  double d_inverse_focal[2];  // du / d(1/f): c_xy c_z / s^2 (a clip's focal length as an unknown)
  // du / droot_image is the 2 x 2 identity.
};

// Projects p; returns false (and leaves `u` unspecified) when the point is
// not in front of the camera (s <= 1e-9 gamma) or gamma <= 0. `focal` is f
// (kWeakPerspective or > 0). `jacobians` may be nullptr.
bool Project(const Camera& camera, double focal, const Vec3& p, Vec2* u,
             ProjectionJacobians* jacobians = nullptr);

// The same with R = exp(r) already computed (a solver projects many points
// with one camera): `rotation` must be exp(camera.rotation) and, when
// jacobians are wanted, `left_jacobian` Jl(r) = Jr(-r).
bool ProjectWith(const Mat3& rotation, const Mat3& left_jacobian, const Camera& camera, double focal,
                 const Vec3& p, Vec2* u, ProjectionJacobians* jacobians);

}  // namespace motionrecon
