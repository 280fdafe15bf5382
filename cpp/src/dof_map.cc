#include "motionrecon/dof_map.h"

#include <cmath>
#include <sstream>

#include "motionrecon/status.h"

namespace motionrecon {

DofMap::DofMap(bool root_translation, std::vector<std::vector<Vec3>> joint_axes)
    : root_translation_(root_translation), axes_(std::move(joint_axes)) {
  offsets_.assign(axes_.size(), -1);
  int next = root_translation_ ? 3 : 0;
  for (size_t j = 0; j < axes_.size(); ++j) {
    auto& axes = axes_[j];
    const std::string where = "DofMap: joint " + std::to_string(j);
    if (axes.size() > 3) {
      throw InvalidArgument(where + " has " + std::to_string(axes.size()) +
                            " axes; a joint has at most 3 rotational DOF");
    }
    for (auto& a : axes) {
      const double n = glm::length(a);
      if (!std::isfinite(n) || n < 1e-9) {
        throw InvalidArgument(where + " has a zero or non-finite axis; give unit axes");
      }
      a /= n;
    }
    // Linear independence: |det| of the axes (padded) must not vanish.
    if (axes.size() == 2 && glm::length(glm::cross(axes[0], axes[1])) < 1e-6) {
      throw InvalidArgument(where + " has two parallel axes; give independent axes");
    }
    if (axes.size() == 3 && std::abs(glm::dot(axes[0], glm::cross(axes[1], axes[2]))) < 1e-6) {
      throw InvalidArgument(where + " has three coplanar axes; give independent axes");
    }
    if (!axes.empty()) {
      offsets_[j] = next;
      next += static_cast<int>(axes.size());
    }
  }
  num_dofs_ = next;
}

Vec3 DofMap::JointIncrement(int j, const double* theta) const {
  Vec3 v(0.0);
  const auto& axes = axes_[j];
  for (size_t k = 0; k < axes.size(); ++k) v += theta[offsets_[j] + k] * axes[k];
  return v;
}

std::string DofMap::Describe(const std::vector<std::string>& joint_names) const {
  std::ostringstream out;
  out << num_dofs_ << " DOF";
  if (root_translation_) out << "\n  root translation: 3";
  for (size_t j = 0; j < axes_.size(); ++j) {
    if (axes_[j].empty()) continue;
    out << "\n  " << (j < joint_names.size() ? joint_names[j] : std::to_string(j)) << ": " << axes_[j].size();
    if (axes_[j].size() == 1) {
      const Vec3& a = axes_[j][0];
      out << " (hinge about " << a.x << " " << a.y << " " << a.z << ")";
    }
  }
  return out.str();
}

}  // namespace motionrecon
