// Private: where each frame's solve starts (paper section 5.3) and cameras for the
// frames that have none.
//
// Paper 5.3 fits the camera to three torso points of the reference pose, the pelvis
// and both hips, before the body moves. We fit it by least squares from several
// headings and keep the fit under which the reference pose best explains all the
// frame's features; when the pelvis or a hip is missing, other torso points stand in.
// Frames where no camera can be fitted take one interpolated between their neighbours.
#pragma once

#include <vector>

#include "frame_problem.h"
#include "motionrecon/camera.h"
#include "motionrecon/pose_solver.h"
#include "motionrecon/skeleton.h"

namespace motionrecon::internal {

// The points the initial camera is fitted to, as slots (indices into a problem's points).
struct TorsoPoints {
  std::vector<int> torso;     // the root and both hips: the paper's three points (may be fewer)
  std::vector<int> fallback;  // other torso points, for frames that miss the root or a hip
};

// The default choice, by the CMU skeleton's joint names: the root (point 0) and
// LeftUpLeg, RightUpLeg; then Spine, Spine1, Neck, LeftArm, RightArm, LeftShoulder,
// RightShoulder, Neck1, Head as fallback, each when it is among `points`. When that
// finds fewer than three torso points and no fallback, the skeleton is taken as not
// CMU-named: the torso is then completed to three with the feature points nearest the
// root in the rest pose (more than 1 cm from it), and the next four are the fallback.
TorsoPoints DefaultTorsoPoints(const Skeleton& skeleton, const std::vector<int>& points);

// Which points paper 5.3's camera of frame `frame` would be fitted to, from the features
// present alone (no fit): kPelvisAndHips, kTorsoPoints, or kNeighbourFrame when the frame has
// too few of them (its start then comes from the nearest frames').
InitialCamera InitialCameraSource(const Shared& sh, int frame);

// Paper 5.3: the camera of frame `frame` from the torso points of `sh` on the reference
// pose, and how it was found (pelvis and hips, or other torso points). Returns false
// when the frame has too few of them or no fitted camera sees every feature from the
// front.
bool InitialCameraOf(const Shared& sh, int frame, Camera* out, InitialCamera* source);

// The camera a fraction t of the way from a to b: slerp of exp(r), gamma and the root
// image linearly.
Camera Interpolate(const Camera& a, const Camera& b, double t);

// Fills the frames without a value (has[f] false) from the nearest frames
// that have one (interpolating between two, copying at the ends).
void FillCameras(std::vector<Camera>* cams, std::vector<char>* has);

}  // namespace motionrecon::internal
