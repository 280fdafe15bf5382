#include "motionrecon/point_targets.h"

#include <Eigen/Dense>
#include <algorithm>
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
      throw InvalidArgument("SolvePointTargets: dofs[" + std::to_string(k) +
                            "] = " + std::to_string(dofs[k]) + " is not a DOF of the map (0.." +
                            std::to_string(n - 1) + ")");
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
  // Targets of one frame are solved together (stacked residuals); each gets the frame's change.
  std::vector<size_t> order(targets.size());
  for (size_t t = 0; t < order.size(); ++t) order[t] = t;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return targets[a].frame < targets[b].frame; });
  FkWorkspace ws(s);
  std::vector<double> theta(n), jac;
  std::vector<int> points;
  for (size_t g0 = 0; g0 < order.size();) {
    size_t g1 = g0;
    while (g1 < order.size() && targets[order[g1]].frame == targets[order[g0]].frame) ++g1;
    const int frame = targets[order[g0]].frame;
    const int m = static_cast<int>(g1 - g0);
    points.assign(m, 0);
    for (int i = 0; i < m; ++i) points[i] = targets[order[g0 + i]].point;
    jac.assign(3 * static_cast<size_t>(m) * n, 0.0);
    std::vector<double> pos(3 * static_cast<size_t>(m));
    Eigen::MatrixXd jk(3 * m, k);
    Eigen::VectorXd r(3 * m);
    std::fill(theta.begin(), theta.end(), 0.0);
    for (int it = 0; it < iterations; ++it) {
      PointJacobian(s, motion.root_position(frame), motion.frame_rotations(frame), theta.data(),
                    points.data(), m, &ws, pos.data(), jac.data());
      for (int i = 0; i < m; ++i) {
        const Vec3& x = targets[order[g0 + i]].target;
        r[3 * i] = x.x - pos[3 * i], r[3 * i + 1] = x.y - pos[3 * i + 1], r[3 * i + 2] = x.z - pos[3 * i + 2];
      }
      for (int row = 0; row < 3 * m; ++row) {
        for (int j = 0; j < k; ++j) jk(row, j) = jac[static_cast<size_t>(row) * n + dofs[j]];
      }
      Eigen::MatrixXd a = jk.transpose() * jk;
      a.diagonal().array() += damping;
      const Eigen::VectorXd step = a.ldlt().solve(jk.transpose() * r);
      if (!step.allFinite()) break;
      for (int j = 0; j < k; ++j) theta[dofs[j]] += step[j];
    }
    for (size_t i = g0; i < g1; ++i) {
      for (int j = 0; j < k; ++j) out[order[i] * dofs.size() + j] = theta[dofs[j]];
    }
    g0 = g1;
  }
  return out;
}

}  // namespace motionrecon
