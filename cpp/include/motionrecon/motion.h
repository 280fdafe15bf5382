// A motion: a skeleton sampled at a uniform frame rate.
//
// Frame f is at time f * frame_time() seconds. Per frame the motion holds the
// root position (metres, world frame: right-handed, Y up) and the local
// rotation of every joint relative to its parent (unit quaternions; in numpy
// arrays (w, x, y, z)). Storage is frame-major: rotation(f, j) is element
// f * num_joints + j. A Motion is a value type; all methods are const.
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

#include "motionrecon/rotation.h"
#include "motionrecon/skeleton.h"

namespace motionrecon {

class Motion {
 public:
  // Validates: skeleton non-null, frame_time finite and > 0, at least one
  // frame, root_positions.size() == F, rotations.size() == F * J, every value
  // finite, every quaternion within 1e-4 of unit length (then normalised).
  // Throws InvalidArgument naming the offending frame and joint.
  Motion(SkeletonPtr skeleton, double frame_time, std::vector<Vec3> root_positions,
         std::vector<Quat> rotations);

  const SkeletonPtr& skeleton_ptr() const { return skeleton_; }
  const Skeleton& skeleton() const { return *skeleton_; }
  double frame_time() const { return frame_time_; }
  double fps() const { return 1.0 / frame_time_; }
  int num_frames() const { return static_cast<int>(root_positions_.size()); }
  int num_joints() const { return skeleton_->num_joints(); }
  // Time of the last frame, (F - 1) * frame_time, seconds.
  double duration() const { return (num_frames() - 1) * frame_time_; }

  const Vec3& root_position(int f) const { return root_positions_[f]; }
  const Quat& rotation(int f, int j) const { return rotations_[f * num_joints() + j]; }
  // Pointer to the J rotations of frame f.
  const Quat* frame_rotations(int f) const { return &rotations_[f * num_joints()]; }
  const std::vector<Vec3>& root_positions() const { return root_positions_; }
  const std::vector<Quat>& rotations() const { return rotations_; }

  // Frames [begin, end) as a new motion (same frame time); throws if the range
  // is empty or outside [0, F].
  Motion Slice(int begin, int end) const;

  // Poses at arbitrary times (seconds, each in [0, duration()] up to 1e-9 s):
  // rotations by short-arc slerp, root positions linearly, between the two
  // neighbouring frames. The result's frame time is `frame_time` (the caller
  // states what spacing the times have). Throws for a time outside the clip
  // or not finite.
  Motion SampleAt(const std::vector<double>& times, double frame_time) const;

  // Poses where every joint has its own time (a timewarp, eq. 1): times is
  // N x J row-major, joint j of output frame i taken at times[i * J + j] as
  // SampleAt does; the root position follows the root joint's (0) time.
  Motion SamplePerJoint(const std::vector<double>& times, double frame_time) const;

  // How far `poses` (N x J rotations, row-major) are from this motion when each
  // joint is taken at its own time shifted: element (s + max_shift) * N * J +
  // i * J + j is the full angle (radians, short arc) between poses[i * J + j]
  // and joint j at times[i * J + j] + s * shift_step (clamped to [0,
  // duration()], sampled as SamplePerJoint does), for s = -max_shift ..
  // max_shift; shift_step 0 means frame_time(). The cost of every shift of a
  // timewarp at once (python/motionrecon/retime.py). Angles below ~1e-8 rad
  // read as 0 (an acos of the quaternions' dot product). Throws for a size
  // mismatch, a time outside the clip, max_shift < 0 or a negative step.
  // num_threads as the solvers' (0: every core); the result does not depend on it.
  std::vector<double> ShiftedAngles(const std::vector<Quat>& poses, const std::vector<double>& times,
                                    int max_shift, int num_threads = 1, double shift_step = 0.0) const;

  // The timewarp refinement's prior cost of every shift (python/motionrecon/retime.py), summed
  // per group of joints: element (g * (2 max_shift + 1) + s + max_shift) * N + i is the sum
  // over the joints j with groups[j] == g of rho(ShiftedAngles' angle of pose i, joint j,
  // shift s), rho the Huber a^2 up to robust_angle and 2 c a - c^2 beyond (robust_angle 0:
  // a^2, and so is inf). groups[j] = -1 leaves joint j out; 0 <= groups[j] < num_groups. Throws as
  // ShiftedAngles does, and for groups of the wrong size or out of range. The result does
  // not depend on num_threads.
  std::vector<double> ShiftedPriorCosts(const std::vector<Quat>& poses, const std::vector<double>& times,
                                        int max_shift, const std::vector<int>& groups, int num_groups,
                                        double robust_angle, int num_threads = 1,
                                        double shift_step = 0.0) const;

  // The motion resampled at `fps` frames per second over [0, duration()]:
  // frames at n / fps for n = 0 .. floor(duration * fps + 1e-9); at most 1e8 frames.
  Motion Resample(double fps) const;

  // Same frames on another skeleton of the same topology (e.g. scaled).
  Motion WithSkeleton(SkeletonPtr skeleton) const;

 private:
  // For data that is already valid (slices, samples): no checks, no renormalisation.
  struct Trusted {};
  Motion(Trusted, SkeletonPtr skeleton, double frame_time, std::vector<Vec3> root_positions,
         std::vector<Quat> rotations);
  // ShiftedAngles' checks, and its angles: take(e, angles) for every pose e, the 2 max_shift
  // + 1 shifts' angles in order (called from num_threads threads, each pose once).
  void CheckShiftArguments(const char* who, size_t num_poses, const std::vector<double>& times, int max_shift,
                           double shift_step) const;
  void ForEachShiftedAngles(const char* who, const std::vector<Quat>& poses, const std::vector<double>& times,
                            int max_shift, int num_threads, double shift_step,
                            const std::function<void(size_t, const double*)>& take) const;

  SkeletonPtr skeleton_;
  double frame_time_;
  std::vector<Vec3> root_positions_;
  std::vector<Quat> rotations_;
};

// The least-cost path through `states` states over `frames` frames, for `problems`
// problems at once (a Viterbi pass; the other half of the timewarp refinement of
// python/motionrecon/retime.py). cost (problems x states x frames, row-major) is what
// each state costs at each frame; from frame k - 1 to k a path moves by steps[t]
// states (state i comes from i - steps[t]) at trans[t], where allowed[(p * frames + k)
// * T + t] is nonzero (T = steps.size(); frame 0's entries are not read). Ties go to
// the first step and the lowest state. Returns problems x frames states, row-major;
// a problem with no finite path gets state 0 throughout. Costs are finite or +inf (a
// state that is out). Throws for sizes that do not match.
std::vector<int> BestStatePaths(const std::vector<double>& cost, int problems, int states, int frames,
                                const std::vector<char>& allowed, const std::vector<int>& steps,
                                const std::vector<double>& trans);

}  // namespace motionrecon
