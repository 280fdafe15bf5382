// BVH (Biovision Hierarchy) reading and writing.
//
// Reading accepts any order and subset of rotation channels per joint, a root
// with position channels, any number of End Sites per joint, and keeps the
// "Frame Time" value exactly. Position values are multiplied by `scale`
// (metres per file unit) so that the library works in metres; rotation
// channels are degrees on disk. Writing restores the file unit
// (skeleton().file_unit()) and each joint's channel order, picks Euler
// angles by a stated rule (EulerBranch, below), and replaces
// the target file atomically: a failure leaves no partial file behind.
//
// Limitation: position channels are supported on the root only.
#pragma once

#include <string>
#include <string_view>

#include "motionrecon/motion.h"

namespace motionrecon {

// Metres per unit of a CMU (cgspeed) BVH file: (1 / 0.45) * 2.54 / 100.
constexpr double kCmuUnitMetres = 0.056444;

// Pass as `scale` to infer the unit (docs/conventions.md): kCmuUnitMetres
// for a CMU skeleton; otherwise from the rest-pose height H in file units,
// read as an adult's height of 1.0 .. 2.5 m: H in [1, 2.5] -> metres,
// [40, 99] -> inches, [100, 250] -> centimetres, [1000, 2500] -> millimetres.
// Any other height is an error that asks for an explicit scale.
constexpr double kAutoScale = 0.0;

// The rotation that turns a Z-up file Y-up: -90 degrees about x (+z -> +y, +y -> -z).
// With UpAxis::kAuto a file is read as Z-up when its rest pose is more than twice as
// tall along z as along y (a person's depth is the small extent); kY and kZ say which
// it is (a rig whose rest pose lies down, or a crouch). Skeleton::file_z_up() says so.
Quat ZUpToYUp();
enum class UpAxis { kAuto, kY, kZ };

// Reads a BVH file. Throws FileFormatError("<path>:<line>: ...") for a file
// that cannot be opened, a syntax error, an unknown channel, a row with the
// wrong number of values, a non-finite value, a truncated file or a missing
// MOTION section.
Motion ReadBvh(const std::string& path, double scale = kAutoScale, UpAxis up = UpAxis::kAuto);

// Parses BVH text; `source_name` is used in error messages.
Motion ParseBvh(std::string_view text, const std::string& source_name, double scale = kAutoScale,
                UpAxis up = UpAxis::kAuto);

// The unit (metres per file unit) kAutoScale picks for a skeleton whose
// offsets are still in file units; throws InvalidArgument if none fits.
double InferBvhScale(const Skeleton& skeleton_in_file_units);

// Which of the angle triplets that give a rotation the writer prints.
//  * kPrincipal: middle angle in [-90, 90] deg, outer angles in [-180, 180].
//  * kContinuous: the triplet (either branch, any 360-degree shift) closest
//    to the previous frame's, so curves never flip or wrap.
//  * kContinuousRoot (default): kContinuous for the root, kPrincipal for the
//    other joints. This is what motion-capture exports usually hold (a root
//    heading that keeps turning past 180 deg, principal joint angles) and it
//    reproduces every shipped CMU clip channel for channel.
enum class EulerBranch { kPrincipal, kContinuous, kContinuousRoot };

// BVH text of a motion. Channel values are printed with `decimals` digits
// after the point; the frame time with the shortest text that reads back
// to the same double.
// `unit` is the metres per unit to write in (e.g. 1 for metres, 0.01 for
// centimetres); 0 writes the skeleton's own file unit (the reference's).
std::string FormatBvh(const Motion& motion, int decimals = 6,
                      EulerBranch branch = EulerBranch::kContinuousRoot, double unit = 0.0);

// Writes FormatBvh(motion) to `path` through a temporary file in the same
// folder and a rename. Throws FileFormatError if the folder is not writable.
void WriteBvh(const Motion& motion, const std::string& path, int decimals = 6,
              EulerBranch branch = EulerBranch::kContinuousRoot, double unit = 0.0);

}  // namespace motionrecon
