#include "motionrecon/motion.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "motionrecon/status.h"
#include "parallel_for.h"
#include "simd.h"

// glibc (2.35 and later) has vector versions of acos and sin (libmvec, linked through libm):
// declared so, the angle loops below run 2 (baseline) or 4 (AVX2) at a time. Other systems
// call the scalar functions in the same loops.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__GLIBC__) && \
    defined(__GLIBC_PREREQ)
#if __GLIBC_PREREQ(2, 35)
#define MR_VECTOR_MATHS 1
extern "C" {
#pragma omp declare simd notinbranch
double acos(double) noexcept;
#pragma omp declare simd notinbranch
double sin(double) noexcept;
}
#endif
#endif
// The loops that call them are marked for vectorising only where they can be (clang warns
// about a marked loop it cannot vectorise).
#if defined(MR_VECTOR_MATHS)
#define MR_SIMD_MATHS _Pragma("omp simd")
#else
#define MR_SIMD_MATHS
#endif

namespace motionrecon {

Motion::Motion(SkeletonPtr skeleton, double frame_time, std::vector<Vec3> root_positions,
               std::vector<Quat> rotations)
    : skeleton_(std::move(skeleton)),
      frame_time_(frame_time),
      root_positions_(std::move(root_positions)),
      rotations_(std::move(rotations)) {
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
                          " quaternions, expected frames x joints = " + std::to_string(f) + " x " +
                          std::to_string(j));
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
      throw InvalidArgument("Motion: rotations[" + std::to_string(i / j) + ", " + std::to_string(i % j) +
                            "] (joint '" + skeleton_->joint_name(i % j) + "') has norm " + std::to_string(n) +
                            "; pass unit quaternions in (w, x, y, z) order");
    }
    q /= n;
  }
}

Motion::Motion(Trusted, SkeletonPtr skeleton, double frame_time, std::vector<Vec3> root_positions,
               std::vector<Quat> rotations)
    : skeleton_(std::move(skeleton)),
      frame_time_(frame_time),
      root_positions_(std::move(root_positions)),
      rotations_(std::move(rotations)) {}

Motion Motion::Slice(int begin, int end) const {
  if (begin < 0 || end > num_frames() || begin >= end) {
    throw InvalidArgument("Motion::Slice: range [" + std::to_string(begin) + ", " + std::to_string(end) +
                          ") is empty or outside [0, " + std::to_string(num_frames()) + ")");
  }
  const int j = num_joints();
  return Motion(Trusted{}, skeleton_, frame_time_,
                std::vector<Vec3>(root_positions_.begin() + begin, root_positions_.begin() + end),
                std::vector<Quat>(rotations_.begin() + static_cast<size_t>(begin) * j,
                                  rotations_.begin() + static_cast<size_t>(end) * j));
}

namespace {

// Frame pair and fraction of time t (seconds) in a clip; throws outside it.
void Bracket(const char* who, size_t index, double t, double frame_time, int last, double duration, int* f0,
             int* f1, double* u) {
  const double tol = 1e-9;
  if (!std::isfinite(t) || t < -tol || t > duration + tol) {
    throw InvalidArgument(std::string(who) + ": times[" + std::to_string(index) + "] = " + std::to_string(t) +
                          " s is outside the clip [0, " + std::to_string(duration) + "] s");
  }
  const double x = std::min(std::max(t / frame_time, 0.0), static_cast<double>(last));
  *f0 = std::min(static_cast<int>(std::floor(x)), last);
  *f1 = std::min(*f0 + 1, last);
  *u = x - *f0;
}

void CheckFrameTime(const char* who, double frame_time) {
  if (!(frame_time > 0.0) || !std::isfinite(frame_time)) {
    throw InvalidArgument(std::string(who) + ": frame_time must be a positive number of seconds");
  }
}

}  // namespace

Motion Motion::SampleAt(const std::vector<double>& times, double frame_time) const {
  const char* who = "Motion::SampleAt";
  if (times.empty()) throw InvalidArgument("Motion::SampleAt: no times given");
  CheckFrameTime(who, frame_time);
  const int j = num_joints();
  std::vector<Vec3> roots(times.size());
  std::vector<Quat> rots(times.size() * j);
  for (size_t i = 0; i < times.size(); ++i) {
    int f0, f1;
    double u;
    Bracket(who, i, times[i], frame_time_, num_frames() - 1, duration(), &f0, &f1, &u);
    roots[i] = (1.0 - u) * root_positions_[f0] + u * root_positions_[f1];
    for (int k = 0; k < j; ++k) {
      rots[i * j + k] = (u == 0.0) ? rotation(f0, k) : Slerp(rotation(f0, k), rotation(f1, k), u);
    }
  }
  return Motion(Trusted{}, skeleton_, frame_time, std::move(roots), std::move(rots));
}

Motion Motion::SamplePerJoint(const std::vector<double>& times, double frame_time) const {
  const char* who = "Motion::SamplePerJoint";
  const size_t j = num_joints();
  if (times.empty() || times.size() % j != 0) {
    throw InvalidArgument("Motion::SamplePerJoint: times must hold N x " + std::to_string(j) +
                          " values (one per joint per output frame), N >= 1; got " +
                          std::to_string(times.size()));
  }
  CheckFrameTime(who, frame_time);
  const size_t n = times.size() / j;
  std::vector<Vec3> roots(n);
  std::vector<Quat> rots(times.size());
  for (size_t i = 0; i < n; ++i) {
    for (size_t k = 0; k < j; ++k) {
      int f0, f1;
      double u;
      Bracket(who, i * j + k, times[i * j + k], frame_time_, num_frames() - 1, duration(), &f0, &f1, &u);
      rots[i * j + k] = (u == 0.0) ? rotation(f0, k) : Slerp(rotation(f0, k), rotation(f1, k), u);
      if (k == 0) roots[i] = (1.0 - u) * root_positions_[f0] + u * root_positions_[f1];
    }
  }
  return Motion(Trusted{}, skeleton_, frame_time, std::move(roots), std::move(rots));
}

namespace {

// The angles of one pose to its joint's shifted samples (Motion::ShiftedAngles), given per
// shift s: the slerp's arguments a1 = (1 - v) W and a2 = v W, the dot products of the pose
// with both ends (da, db, the second on the short arc) and 1 / sin W; where that is 0 (a
// sample on a frame, or W ~ 0) the dot product with the sample is `direct` (else 0).
// (Three loops: with a select before a call GCC keeps the loop scalar.)
MR_VECTOR_CLONES void ArcAngles(int n, const double* a1, const double* a2, const double* da, const double* db,
                                const double* inverse_sine, const double* direct, double* out) {
  // <p, slerp(a, b, v)> = (sin((1 - v) W) <p, a> + sin(v W) <p, +-b>) / sin W.
  MR_SIMD_MATHS
  for (int s = 0; s < n; ++s)
    out[s] = direct[s] + (::sin(a1[s]) * da[s] + ::sin(a2[s]) * db[s]) * inverse_sine[s];
  for (int s = 0; s < n; ++s) out[s] = std::min(std::abs(out[s]), 1.0);  // (vectorised as it is)
  MR_SIMD_MATHS
  for (int s = 0; s < n; ++s) out[s] = 2.0 * ::acos(out[s]);
}

}  // namespace

void Motion::CheckShiftArguments(const char* who, size_t num_poses, const std::vector<double>& times,
                                 int max_shift, double shift_step) const {
  const size_t j = num_joints();
  if (times.empty() || times.size() % j != 0 || num_poses != times.size()) {
    throw InvalidArgument(std::string(who) + ": poses and times must both hold N x " + std::to_string(j) +
                          " values (one per joint per frame), N >= 1; got " + std::to_string(num_poses) +
                          " and " + std::to_string(times.size()));
  }
  if (max_shift < 0) throw InvalidArgument(std::string(who) + ": max_shift must be >= 0 steps");
  if (!(shift_step >= 0.0) || !std::isfinite(shift_step)) {
    throw InvalidArgument(std::string(who) + ": shift_step must be a finite number of seconds >= 0");
  }
}

void Motion::ForEachShiftedAngles(const char* who, const std::vector<Quat>& poses,
                                  const std::vector<double>& times, int max_shift, int num_threads,
                                  double shift_step,
                                  const std::function<void(size_t, const double*)>& take) const {
  const size_t j = num_joints();
  const int last = num_frames() - 1;
  // Per pair of neighbouring frames (f, f + 1) and joint: the short arc's angle
  // Omega (half the rotation angle), 1 / sin Omega and the sign that puts f + 1 on it.
  const size_t pairs = static_cast<size_t>(std::max(last, 0)) * j;
  std::vector<double> omega(pairs), inverse_sine(pairs), flip(pairs);
  for (int f = 0; f < last; ++f) {
    for (size_t k = 0; k < j; ++k) {
      const double c = glm::dot(rotation(f, k), rotation(f + 1, k));
      const size_t i = f * j + k;
      flip[i] = c < 0.0 ? -1.0 : 1.0;
      omega[i] = std::acos(std::min(std::abs(c), 1.0));
      inverse_sine[i] = omega[i] < 1e-9 ? 0.0 : 1.0 / std::sin(omega[i]);  // (0: interpolated linearly)
    }
  }
  const size_t n = times.size();
  const int shifts = 2 * max_shift + 1;
  const int frames = static_cast<int>(n / j);
  const double step = shift_step > 0.0 ? shift_step : frame_time_;
  const double end_time = duration();
  internal::ParallelForChunks(frames, num_threads, 1, [&](int begin, int end) {
    std::vector<double> buffer(7 * static_cast<size_t>(shifts));
    double* a1 = buffer.data();
    double *a2 = a1 + shifts, *da = a2 + shifts, *db = da + shifts, *inv = db + shifts;
    double *direct = inv + shifts, *angles = direct + shifts;
    for (size_t e = static_cast<size_t>(begin) * j; e < static_cast<size_t>(end) * j; ++e) {
      const size_t k = e % j;
      int f0, f1;
      double u;
      Bracket(who, e, times[e], frame_time_, last, end_time, &f0, &f1, &u);  // (checks the time)
      const Quat& p = poses[e];
      for (int s = 0; s < shifts; ++s) {
        const double t =
            std::min(std::max(times[e] + (static_cast<double>(s) - max_shift) * step, 0.0), end_time);
        const double x = std::min(t / frame_time_, static_cast<double>(last));
        const int g = std::min(static_cast<int>(std::floor(x)), last);
        const double v = x - g;
        a1[s] = a2[s] = da[s] = db[s] = inv[s] = 0.0;
        if (g >= last || v == 0.0) {
          direct[s] = glm::dot(p, rotation(g, k));
          continue;
        }
        const size_t pair = static_cast<size_t>(g) * j + k;
        const double a = glm::dot(p, rotation(g, k)), b = flip[pair] * glm::dot(p, rotation(g + 1, k));
        if (inverse_sine[pair] == 0.0) {
          direct[s] = (1.0 - v) * a + v * b;  // W ~ 0: linear
          continue;
        }
        direct[s] = 0.0;
        da[s] = a;
        db[s] = b;
        inv[s] = inverse_sine[pair];
        a1[s] = (1.0 - v) * omega[pair];
        a2[s] = v * omega[pair];
      }
      ArcAngles(shifts, a1, a2, da, db, inv, direct, angles);
      take(e, angles);
    }
  });
}

std::vector<double> Motion::ShiftedAngles(const std::vector<Quat>& poses, const std::vector<double>& times,
                                          int max_shift, int num_threads, double shift_step) const {
  const char* who = "Motion::ShiftedAngles";
  CheckShiftArguments(who, poses.size(), times, max_shift, shift_step);
  const size_t n = times.size();
  std::vector<double> out((2 * static_cast<size_t>(max_shift) + 1) * n);
  ForEachShiftedAngles(who, poses, times, max_shift, num_threads, shift_step, [&](size_t e, const double* a) {
    for (int s = 0; s <= 2 * max_shift; ++s) out[s * n + e] = a[s];
  });
  return out;
}

std::vector<double> Motion::ShiftedPriorCosts(const std::vector<Quat>& poses,
                                              const std::vector<double>& times, int max_shift,
                                              const std::vector<int>& groups, int num_groups,
                                              double robust_angle, int num_threads, double shift_step) const {
  const char* who = "Motion::ShiftedPriorCosts";
  CheckShiftArguments(who, poses.size(), times, max_shift, shift_step);
  const size_t j = num_joints();
  if (groups.size() != j || num_groups < 0) {
    throw InvalidArgument(std::string(who) + ": groups must hold one entry per joint (" + std::to_string(j) +
                          "), got " + std::to_string(groups.size()) + "; num_groups must be >= 0");
  }
  for (size_t k = 0; k < j; ++k) {
    if (groups[k] < -1 || groups[k] >= num_groups) {
      throw InvalidArgument(std::string(who) + ": groups[" + std::to_string(k) +
                            "] = " + std::to_string(groups[k]) + " is not a group 0.." +
                            std::to_string(num_groups - 1) + " or -1 (left out)");
    }
  }
  if (!(robust_angle >= 0.0)) {
    throw InvalidArgument(std::string(who) + ": robust_angle must be a number of radians >= 0 (inf: a^2)");
  }
  const size_t frames = times.size() / j;
  const int shifts = 2 * max_shift + 1;
  std::vector<double> out(static_cast<size_t>(num_groups) * shifts * frames, 0.0);
  const double c = robust_angle;
  // Each frame is one thread's: its joints add to its entries in joint order.
  ForEachShiftedAngles(who, poses, times, max_shift, num_threads, shift_step, [&](size_t e, const double* a) {
    const int g = groups[e % j];
    if (g < 0) return;
    double* row = &out[static_cast<size_t>(g) * shifts * frames + e / j];
    for (int s = 0; s < shifts; ++s) {
      // The clip solve's prior Huber: a^2 up to c, 2 c a - c^2 beyond (m (2 a - m), m = min(a, c)).
      const double m = std::min(a[s], c);
      row[static_cast<size_t>(s) * frames] += c > 0.0 ? (2.0 * a[s] - m) * m : a[s] * a[s];
    }
  });
  return out;
}

std::vector<int> BestStatePaths(const std::vector<double>& cost, int problems, int states, int frames,
                                const std::vector<char>& allowed, const std::vector<int>& steps,
                                const std::vector<double>& trans) {
  const int nt = static_cast<int>(steps.size());
  if (problems < 0 || states < 1 || frames < 1 || nt < 1 || trans.size() != steps.size() ||
      cost.size() != static_cast<size_t>(problems) * states * frames ||
      allowed.size() != static_cast<size_t>(problems) * frames * nt) {
    throw InvalidArgument(
        "BestStatePaths: cost must hold problems x states x frames values, allowed "
        "problems x frames x steps, trans one per step (states, frames, steps >= 1)");
  }
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<int> path(static_cast<size_t>(problems) * frames);
  std::vector<double> now(states), next(states);
  std::vector<int> back(static_cast<size_t>(frames) * states);
  for (int p = 0; p < problems; ++p) {
    const double* c = &cost[static_cast<size_t>(p) * states * frames];
    for (int i = 0; i < states; ++i) now[i] = c[static_cast<size_t>(i) * frames];
    for (int k = 1; k < frames; ++k) {
      const char* ok = &allowed[(static_cast<size_t>(p) * frames + k) * nt];
      for (int i = 0; i < states; ++i) {
        double best = kInf;
        int from = 0;
        for (int t = 0; t < nt; ++t) {
          const int j = i - steps[t];
          const double v = (j >= 0 && j < states && ok[t]) ? now[j] + trans[t] : kInf;
          if (t == 0 || v < best) best = v, from = j;
        }
        back[static_cast<size_t>(k) * states + i] = from;
        next[i] = best + c[static_cast<size_t>(i) * frames + k];
      }
      now.swap(next);
    }
    int* out = &path[static_cast<size_t>(p) * frames];
    const auto best = std::min_element(now.begin(), now.end());
    if (!(*best < kInf)) {  // no finite path: state 0 throughout, as documented
      std::fill(out, out + frames, 0);
      continue;
    }
    out[frames - 1] = static_cast<int>(best - now.begin());
    for (int k = frames - 1; k > 0; --k) {
      const int from = back[static_cast<size_t>(k) * states + out[k]];
      out[k - 1] = from >= 0 && from < states ? from : 0;
    }
  }
  return path;
}

Motion Motion::Resample(double fps) const {
  if (!(fps > 0.0) || !std::isfinite(fps)) {
    throw InvalidArgument("Motion::Resample: fps must be a positive number");
  }
  const double count = std::floor(duration() * fps + 1e-9) + 1.0;
  if (count > 1e8) {
    throw InvalidArgument("Motion::Resample: " + std::to_string(fps) +
                          " fps would give more than 1e8 frames");
  }
  const int n = static_cast<int>(count);
  std::vector<double> times(n);
  for (int i = 0; i < n; ++i) times[i] = std::min(i / fps, duration());
  return SampleAt(times, 1.0 / fps);
}

Motion Motion::WithSkeleton(SkeletonPtr skeleton) const {
  if (!skeleton || !skeleton->SameTopology(*skeleton_)) {
    throw InvalidArgument(
        "Motion::WithSkeleton: the new skeleton must have the same joints, "
        "parents and End Sites");
  }
  return Motion(Trusted{}, std::move(skeleton), frame_time_, root_positions_, rotations_);
}

}  // namespace motionrecon
