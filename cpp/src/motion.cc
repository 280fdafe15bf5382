#include "motionrecon/motion.h"

#include <algorithm>
#include <cmath>

#include "motionrecon/status.h"

namespace motionrecon {

Motion::Motion(SkeletonPtr skeleton, double frame_time, std::vector<Vec3> root_positions,
               std::vector<Quat> rotations)
    : skeleton_(std::move(skeleton)), frame_time_(frame_time),
      root_positions_(std::move(root_positions)), rotations_(std::move(rotations)) {
  if (!skeleton_) throw InvalidArgument("Motion: skeleton is null");
  if (!(frame_time_ > 0.0) || !std::isfinite(frame_time_)) {
    throw InvalidArgument("Motion: frame_time must be a positive number of seconds, got " +
                          std::to_string(frame_time_));
  }
  const size_t f = root_positions_.size();
  const size_t j = skeleton_->num_joints();
  if (f == 0) throw InvalidArgument("Motion: needs at least one frame");
  if (rotations_.size() != f * j) {
    throw InvalidArgument("Motion: rotations hold " + std::to_string(rotations_.size()) +
                          " quaternions, expected frames x joints = " + std::to_string(f) +
                          " x " + std::to_string(j));
  }
  for (size_t i = 0; i < f; ++i) {
    const Vec3& p = root_positions_[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      throw InvalidArgument("Motion: root_positions[" + std::to_string(i) + "] is not finite");
    }
  }
  for (size_t i = 0; i < rotations_.size(); ++i) {
    Quat& q = rotations_[i];
    const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    if (!std::isfinite(n) || std::abs(n - 1.0) > 1e-4) {
      throw InvalidArgument("Motion: rotations[" + std::to_string(i / j) + ", " +
                            std::to_string(i % j) + "] (joint '" + skeleton_->joint_name(i % j) +
                            "') has norm " + std::to_string(n) +
                            "; pass unit quaternions in (w, x, y, z) order");
    }
    q /= n;
  }
}

Motion::Motion(Trusted, SkeletonPtr skeleton, double frame_time, std::vector<Vec3> root_positions,
               std::vector<Quat> rotations)
    : skeleton_(std::move(skeleton)), frame_time_(frame_time),
      root_positions_(std::move(root_positions)), rotations_(std::move(rotations)) {}

Motion Motion::Slice(int begin, int end) const {
  if (begin < 0 || end > num_frames() || begin >= end) {
    throw InvalidArgument("Motion::Slice: range [" + std::to_string(begin) + ", " +
                          std::to_string(end) + ") is empty or outside [0, " +
                          std::to_string(num_frames()) + ")");
  }
  const int j = num_joints();
  return Motion(Trusted{}, skeleton_, frame_time_,
                std::vector<Vec3>(root_positions_.begin() + begin, root_positions_.begin() + end),
                std::vector<Quat>(rotations_.begin() + static_cast<size_t>(begin) * j,
                                  rotations_.begin() + static_cast<size_t>(end) * j));
}

Motion Motion::SampleAt(const std::vector<double>& times, double frame_time) const {
  if (times.empty()) throw InvalidArgument("Motion::SampleAt: no times given");
  const double tol = 1e-9;
  const int j = num_joints();
  const int last = num_frames() - 1;
  std::vector<Vec3> roots(times.size());
  std::vector<Quat> rots(times.size() * j);
  for (size_t i = 0; i < times.size(); ++i) {
    const double t = times[i];
    if (!std::isfinite(t) || t < -tol || t > duration() + tol) {
      throw InvalidArgument("Motion::SampleAt: times[" + std::to_string(i) + "] = " +
                            std::to_string(t) + " s is outside the clip [0, " +
                            std::to_string(duration()) + "] s");
    }
    const double x = std::min(std::max(t / frame_time_, 0.0), static_cast<double>(last));
    const int f0 = std::min(static_cast<int>(std::floor(x)), last);
    const int f1 = std::min(f0 + 1, last);
    const double u = x - f0;
    roots[i] = (1.0 - u) * root_positions_[f0] + u * root_positions_[f1];
    for (int k = 0; k < j; ++k) {
      rots[i * j + k] = (u == 0.0) ? rotation(f0, k) : Slerp(rotation(f0, k), rotation(f1, k), u);
    }
  }
  if (!(frame_time > 0.0) || !std::isfinite(frame_time)) {
    throw InvalidArgument("Motion::SampleAt: frame_time must be a positive number of seconds");
  }
  return Motion(Trusted{}, skeleton_, frame_time, std::move(roots), std::move(rots));
}

Motion Motion::Resample(double fps) const {
  if (!(fps > 0.0) || !std::isfinite(fps)) {
    throw InvalidArgument("Motion::Resample: fps must be a positive number");
  }
  const double count = std::floor(duration() * fps + 1e-9) + 1.0;
  if (count > 1e8) {
    throw InvalidArgument("Motion::Resample: " + std::to_string(fps) + " fps would give more than 1e8 frames");
  }
  const int n = static_cast<int>(count);
  std::vector<double> times(n);
  for (int i = 0; i < n; ++i) times[i] = std::min(i / fps, duration());
  return SampleAt(times, 1.0 / fps);
}

Motion Motion::WithSkeleton(SkeletonPtr skeleton) const {
  if (!skeleton || !skeleton->SameTopology(*skeleton_)) {
    throw InvalidArgument("Motion::WithSkeleton: the new skeleton must have the same joints, "
                          "parents and End Sites");
  }
  return Motion(Trusted{}, std::move(skeleton), frame_time_, root_positions_, rotations_);
}

}  // namespace motionrecon
