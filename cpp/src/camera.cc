#include "motionrecon/camera.h"

namespace motionrecon {

bool ProjectWith(const Mat3& rotation, const Mat3& left_jacobian, const Camera& camera, double focal,
                 const Vec3& p, Vec2* u, ProjectionJacobians* jac) {
  if (!(camera.gamma > 0.0)) return false;
  const Vec3 c = rotation * p;
  const double inv_f = std::isinf(focal) ? 0.0 : 1.0 / focal;
  const double s = camera.gamma - c.z * inv_f;
  if (!(s > 1e-9 * camera.gamma)) return false;
  const double inv_s = 1.0 / s;
  *u = camera.root_image + Vec2(c.x * inv_s, c.y * inv_s);
  if (!jac) return true;
  // du/dc = [1/s 0 cx/(f s^2); 0 1/s cy/(f s^2)]
  const double k = inv_f * inv_s * inv_s;
  const double du_dc[2][3] = {{inv_s, 0.0, c.x * k}, {0.0, inv_s, c.y * k}};
  // dc/dp = R; dc/dr = -[c]x Jl(r).
  const Mat3 dc_dr = -Skew(c) * left_jacobian;
  for (int row = 0; row < 2; ++row) {
    for (int col = 0; col < 3; ++col) {
      double dp = 0.0, dr = 0.0;
      for (int m = 0; m < 3; ++m) {
        dp += du_dc[row][m] * rotation[col][m];  // GLM: [column][row]
        dr += du_dc[row][m] * dc_dr[col][m];
      }
      jac->d_point[row][col] = dp;
      jac->d_rotation[row][col] = dr;
    }
  }
  jac->d_gamma[0] = -c.x * inv_s * inv_s;
  jac->d_gamma[1] = -c.y * inv_s * inv_s;
  jac->d_inverse_focal[0] = c.x * c.z * inv_s * inv_s;
  jac->d_inverse_focal[1] = c.y * c.z * inv_s * inv_s;
  return true;
}

bool Project(const Camera& camera, double focal, const Vec3& p, Vec2* u, ProjectionJacobians* jacobians) {
  const Mat3 r = glm::mat3_cast(QuatExp(camera.rotation));
  const Mat3 jl = jacobians ? RightJacobian(-camera.rotation) : Mat3(1.0);
  return ProjectWith(r, jl, camera, focal, p, u, jacobians);
}

}  // namespace motionrecon
