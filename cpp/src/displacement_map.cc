#include "motionrecon/displacement_map.h"

#include <algorithm>
#include <cmath>

#include "motionrecon/forward_kinematics.h"
#include "motionrecon/status.h"
#include "small_solve.h"

namespace motionrecon {
namespace {

void CheckPair(const Motion& x, const Motion& reference) {
  if (!x.skeleton().SameTopology(reference.skeleton())) {
    throw InvalidArgument("displacement map: the motions have different skeletons (joint names or parents)");
  }
  if (x.num_frames() != reference.num_frames()) {
    throw InvalidArgument("displacement map: the motions have " + std::to_string(x.num_frames()) + " and " +
                          std::to_string(reference.num_frames()) +
                          " frames; resample one of them to the other's times first");
  }
}

// Least-squares coordinates of v in the axes (k <= 3, independent).
void Project(const std::vector<Vec3>& axes, const Vec3& v, double* out) {
  const int k = static_cast<int>(axes.size());
  if (k == 0) return;
  double g[4][4] = {}, r[4] = {}, x[4] = {};
  for (int a = 0; a < k; ++a) {
    r[a] = glm::dot(axes[a], v);
    for (int b = 0; b < k; ++b) g[a][b] = glm::dot(axes[a], axes[b]);
  }
  internal::SolveSmall(g, r, k, x);  // the k x k Gram matrix of the axes
  for (int a = 0; a < k; ++a) out[a] = x[a];
}

}  // namespace

Displacement DisplacementOf(const Motion& x, const Motion& reference) {
  CheckPair(x, reference);
  Displacement d;
  d.num_frames = x.num_frames();
  d.num_joints = x.num_joints();
  d.root.resize(d.num_frames);
  d.rotations.resize(static_cast<size_t>(d.num_frames) * d.num_joints);
  for (int f = 0; f < d.num_frames; ++f) {
    d.root[f] = x.root_position(f) - reference.root_position(f);
    for (int j = 0; j < d.num_joints; ++j) {
      d.rotations[f * d.num_joints + j] =
          QuatLog(glm::conjugate(reference.rotation(f, j)) * x.rotation(f, j));
    }
  }
  return d;
}

Motion AddDisplacement(const Motion& reference, const Displacement& d) {
  if (d.num_frames != reference.num_frames() || d.num_joints != reference.num_joints() ||
      d.root.size() != static_cast<size_t>(d.num_frames) ||
      d.rotations.size() != static_cast<size_t>(d.num_frames) * d.num_joints) {
    throw InvalidArgument("Add: the displacement has " + std::to_string(d.num_frames) + " frames x " +
                          std::to_string(d.num_joints) + " joints, the reference " +
                          std::to_string(reference.num_frames()) + " x " +
                          std::to_string(reference.num_joints()));
  }
  std::vector<Vec3> roots(d.num_frames);
  std::vector<Quat> rots(d.rotations.size());
  for (int f = 0; f < d.num_frames; ++f) {
    roots[f] = reference.root_position(f) + d.root[f];
    for (int j = 0; j < d.num_joints; ++j) {
      rots[f * d.num_joints + j] = reference.rotation(f, j) * QuatExp(d.rotations[f * d.num_joints + j]);
    }
  }
  return Motion(reference.skeleton_ptr(), reference.frame_time(), std::move(roots), std::move(rots));
}

std::vector<double> DofDisplacementOf(const Motion& x, const Motion& reference) {
  const Displacement d = DisplacementOf(x, reference);
  const DofMap& map = reference.skeleton().dof_map();
  const int n = map.num_dofs();
  std::vector<double> theta(static_cast<size_t>(d.num_frames) * n, 0.0);
  for (int f = 0; f < d.num_frames; ++f) {
    double* row = &theta[static_cast<size_t>(f) * n];
    if (map.root_translation()) row[0] = d.root[f].x, row[1] = d.root[f].y, row[2] = d.root[f].z;
    for (int j = 0; j < d.num_joints; ++j) {
      if (map.joint_dofs(j) > 0)
        Project(map.axes(j), d.rotations[f * d.num_joints + j], row + map.joint_offset(j));
    }
  }
  return theta;
}

Motion AddDofDisplacement(const Motion& reference, const std::vector<double>& theta) {
  const Skeleton& s = reference.skeleton();
  const int n = s.dof_map().num_dofs();
  const int nf = reference.num_frames();
  if (theta.size() != static_cast<size_t>(nf) * n) {
    throw InvalidArgument("AddDofs: expected frames x DOF = " + std::to_string(nf) + " x " +
                          std::to_string(n) + " values, got " + std::to_string(theta.size()));
  }
  for (size_t i = 0; i < theta.size(); ++i) {
    if (!std::isfinite(theta[i])) {
      throw InvalidArgument("AddDofs: theta[" + std::to_string(i / n) + ", " + std::to_string(i % n) +
                            "] is not finite");
    }
  }
  FkWorkspace ws(s);
  std::vector<Vec3> roots(nf);
  std::vector<Quat> rots(static_cast<size_t>(nf) * s.num_joints());
  for (int f = 0; f < nf; ++f) {
    const double* t = &theta[static_cast<size_t>(f) * n];
    PoseWithDofs(s, reference.root_position(f), reference.frame_rotations(f), t, &ws);
    roots[f] = ws.positions[0];
    std::copy(ws.local_rotations.begin(), ws.local_rotations.end(),
              rots.begin() + static_cast<size_t>(f) * s.num_joints());
  }
  return Motion(reference.skeleton_ptr(), reference.frame_time(), std::move(roots), std::move(rots));
}

Motion SmoothDofDisplacement(const Motion& reference, const std::vector<double>& sample_times,
                             const std::vector<double>& theta, const std::vector<double>& weights,
                             MultilevelBSpline::Options options) {
  const int n = reference.skeleton().dof_map().num_dofs();
  const int k = static_cast<int>(sample_times.size());
  if (theta.size() != static_cast<size_t>(k) * n) {
    throw InvalidArgument("SmoothDofDisplacement: theta must hold samples x DOF = " + std::to_string(k) +
                          " x " + std::to_string(n) + " values");
  }
  if (!weights.empty() && weights.size() != sample_times.size()) {
    throw InvalidArgument("SmoothDofDisplacement: weights must be empty or one per sample");
  }
  if (std::isnan(options.start)) options.start = 0.0;
  if (std::isnan(options.end)) options.end = reference.duration();
  if (options.start > 1e-9 || options.end < reference.duration() - 1e-9) {
    throw InvalidArgument("SmoothDofDisplacement: the domain must cover the reference clip [0, " +
                          std::to_string(reference.duration()) + "] s");
  }
  const MultilevelBSpline spline = MultilevelBSpline::Fit(
      sample_times.data(), k, theta.data(), n, weights.empty() ? nullptr : weights.data(), options);
  std::vector<double> times(reference.num_frames());
  for (int f = 0; f < reference.num_frames(); ++f)
    times[f] = std::min(f * reference.frame_time(), options.end);
  std::vector<double> dense(static_cast<size_t>(reference.num_frames()) * n);
  spline.Evaluate(times.data(), reference.num_frames(), dense.data());
  return AddDofDisplacement(reference, dense);
}

}  // namespace motionrecon
