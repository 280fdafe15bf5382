#include "motionrecon/point_targets.h"

#include <Eigen/Dense>

#include <cmath>
#include <string>

#include "motionrecon/forward_kinematics.h"
#include "motionrecon/status.h"

namespace motionrecon {

std::vector<double> SolvePointTargets(const Motion& motion, const std::vector<PointTarget>& targets,
                                      const std::vector<int>& dofs, int iterations, double damping) {
  const Skeleton& s = motion.skeleton();
  const int n = s.dof_map().num_dofs();
  if (iterations < 1) throw InvalidArgument("SolvePointTargets: iterations must be >= 1");
  if (!(damping >= 0.0) || !std::isfinite(damping)) {
    throw InvalidArgument("SolvePointTargets: damping must be a finite number >= 0");
  }
  for (size_t k = 0; k < dofs.size(); ++k) {
    if (dofs[k] < 0 || dofs[k] >= n) {
      throw InvalidArgument("SolvePointTargets: dofs[" + std::to_string(k) + "] = " + std::to_string(dofs[k]) +
                            " is not a DOF of the map (0.." + std::to_string(n - 1) + ")");
    }
  }
  for (size_t t = 0; t < targets.size(); ++t) {
    const PointTarget& g = targets[t];
    if (g.frame < 0 || g.frame >= motion.num_frames() || g.point < 0 || g.point >= s.num_points() ||
        !std::isfinite(g.target.x) || !std::isfinite(g.target.y) || !std::isfinite(g.target.z)) {
      throw InvalidArgument("SolvePointTargets: target " + std::to_string(t) +
                            " has a frame or point out of range or a non-finite position");
    }
  }
  const int k = static_cast<int>(dofs.size());
  std::vector<double> out(targets.size() * dofs.size(), 0.0);
  if (k == 0) return out;
  FkWorkspace ws(s);
  std::vector<double> theta(n), jac(3 * static_cast<size_t>(n));
  Eigen::MatrixXd jk(3, k);
  for (size_t t = 0; t < targets.size(); ++t) {
    const PointTarget& g = targets[t];
    std::fill(theta.begin(), theta.end(), 0.0);
    for (int it = 0; it < iterations; ++it) {
      double p[3];
      PointJacobian(s, motion.root_position(g.frame), motion.frame_rotations(g.frame), theta.data(), &g.point, 1,
                    &ws, p, jac.data());
      const Eigen::Vector3d r(g.target.x - p[0], g.target.y - p[1], g.target.z - p[2]);
      for (int c = 0; c < 3; ++c) {
        for (int j = 0; j < k; ++j) jk(c, j) = jac[static_cast<size_t>(c) * n + dofs[j]];
      }
      Eigen::MatrixXd a = jk.transpose() * jk;
      a.diagonal().array() += damping;
      const Eigen::VectorXd step = a.ldlt().solve(jk.transpose() * r);
      if (!step.allFinite()) break;
      for (int j = 0; j < k; ++j) theta[dofs[j]] += step[j];
    }
    for (int j = 0; j < k; ++j) out[t * dofs.size() + j] = theta[dofs[j]];
  }
  return out;
}

}  // namespace motionrecon
