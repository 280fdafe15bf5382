#include "initial_camera.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "camera_fit.h"
#include "motionrecon/rotation.h"

namespace motionrecon::internal {
namespace {

// Starting headings of the initial-camera fit, evenly around the vertical.
constexpr int kCameraStarts = 4;

// The CMU skeleton's names of the paper's two hip points and of the other torso points.
constexpr const char* kCmuHips[] = {"LeftUpLeg", "RightUpLeg"};
constexpr const char* kCmuOtherTorso[] = {"Spine",        "Spine1",        "Neck",  "LeftArm", "RightArm",
                                          "LeftShoulder", "RightShoulder", "Neck1", "Head"};

}  // namespace

TorsoPoints DefaultTorsoPoints(const Skeleton& skel, const std::vector<int>& points) {
  TorsoPoints t;
  const int root_slot = SlotOf(points, 0);
  auto slot_named = [&](const char* name) {
    const int p = skel.FindPoint(name);
    return p < 0 ? -1 : SlotOf(points, p);
  };
  if (root_slot >= 0) t.torso.push_back(root_slot);
  for (const char* hip : kCmuHips) {
    if (int s = slot_named(hip); s >= 0) t.torso.push_back(s);
  }
  for (const char* name : kCmuOtherTorso) {
    if (int s = slot_named(name); s >= 0) t.fallback.push_back(s);
  }
  if (t.torso.size() < 3 && t.fallback.empty()) {
    // Not a CMU-named skeleton: the torso is the feature points nearest the root in the rest pose.
    const auto rest = skel.RestPositions();
    std::vector<std::pair<double, int>> by_distance;
    for (size_t s = 0; s < points.size(); ++s) {
      if (static_cast<int>(s) == root_slot) continue;
      by_distance.push_back({glm::length(rest[points[s]] - rest[0]), static_cast<int>(s)});
    }
    std::sort(by_distance.begin(), by_distance.end());
    for (const auto& [d, s] : by_distance) {
      if (d < 0.01) continue;
      (t.torso.size() < 3 ? t.torso : t.fallback).push_back(s);
      if (t.fallback.size() >= 4) break;
    }
  }
  return t;
}

// Paper 5.3: the camera from the pelvis and both hips of the reference pose,
// by least squares, from several starting orientations; among the local
// minima (a weak-perspective view of three points has a mirror ambiguity),
// the one that best explains all the frame's features. Falls back to other
// torso points. Returns false if the frame has too few of them.
namespace {

// The torso points paper 5.3's camera of the frame is fitted to, and how they were chosen.
std::vector<int> CameraPoints(const Shared& sh, int frame, InitialCamera* source) {
  const PoseProblem& p = sh.problem;
  const bool root_present = sh.root_slot >= 0 && Weight(p, frame, sh.root_slot) > 0.0;
  auto present = [&](const std::vector<int>& slots) {
    std::vector<int> out_slots;
    for (int s : slots) {
      if (Weight(p, frame, s) > 0.0 && s != sh.root_slot) out_slots.push_back(s);
    }
    return out_slots;
  };
  std::vector<int> use = present(sh.torso_slots);
  *source = InitialCamera::kPelvisAndHips;
  if (!root_present || use.size() < 2) {
    *source = InitialCamera::kTorsoPoints;
    std::vector<int> all = sh.torso_slots;
    all.insert(all.end(), sh.fallback_slots.begin(), sh.fallback_slots.end());
    use = present(all);
  }
  if (use.size() < (root_present ? 2u : 3u)) {
    *source = InitialCamera::kNeighbourFrame;
    use.clear();
  }
  return use;
}

}  // namespace

InitialCamera InitialCameraSource(const Shared& sh, int frame) {
  InitialCamera source;
  CameraPoints(sh, frame, &source);
  return source;
}

bool InitialCameraOf(const Shared& sh, int frame, Camera* out, InitialCamera* source) {
  const PoseProblem& p = sh.problem;
  const bool root_present = sh.root_slot >= 0 && Weight(p, frame, sh.root_slot) > 0.0;
  const std::vector<int> use = CameraPoints(sh, frame, source);
  if (use.empty()) return false;
  // The reference pose's points, once: the fits move only the camera (camera_fit.h).
  thread_local std::vector<Vec3> positions, used;
  FramePointPositions(sh, frame, nullptr, &positions);
  used.clear();
  for (int s : use) used.push_back(positions[s]);
  const CameraFit fit(sh, frame, use, used.data());
  // Scale guess: root-relative spread in 3D (reference pose) over its spread in 2D.
  Vec2 centre =
      root_present ? Vec2(Feature(p, frame, sh.root_slot)[0], Feature(p, frame, sh.root_slot)[1]) : Vec2(0.0);
  if (!root_present) {
    for (int s : use) centre += Vec2(Feature(p, frame, s)[0], Feature(p, frame, s)[1]) / double(use.size());
  }
  double spread3 = 0.0, spread2 = 0.0;
  for (size_t i = 0; i < use.size(); ++i) {
    spread3 += glm::dot(used[i], used[i]);
    const Vec2 d = Vec2(Feature(p, frame, use[i])[0], Feature(p, frame, use[i])[1]) - centre;
    spread2 += glm::dot(d, d);
  }
  double gamma0 = spread2 > 1e-12 ? std::sqrt(spread3 / spread2) : 1.0;
  // Points that all sit on the root in the reference pose (spread3 = 0) give no scale: a start
  // at gamma 0 would project to infinity. Keep it to a range a real camera can have.
  gamma0 = std::isfinite(gamma0) ? std::clamp(gamma0, 1e-3, 1e6) : 1.0;
  if (std::isfinite(sh.options.focal_length)) {
    // Perspective: start with every point well in front (s = gamma - c_z / f > 0).
    double reach = 0.0;
    for (size_t i = 0; i < use.size(); ++i) reach = std::max(reach, glm::length(used[i]));
    gamma0 = std::max(gamma0, 2.0 * reach / sh.options.focal_length);
  }
  // All features at the reference pose, to choose between the candidates.
  std::vector<int> everything(p.points.size());
  for (size_t s = 0; s < everything.size(); ++s) everything[s] = static_cast<int>(s);
  const CameraFit judge(sh, frame, everything, positions.data());
  double best = INFINITY;
  for (int yaw = 0; yaw < kCameraStarts; ++yaw) {
    Camera start;
    start.rotation = Vec3(0.0, yaw * 2.0 * kPi / kCameraStarts, 0.0);
    start.gamma = gamma0;
    start.root_image = centre;
    int iterations = 0;
    bool converged = false;
    if (!fit.Solve(&start, &iterations, &converged)) continue;
    if (!judge.AllInFront(start)) continue;  // a camera that sees a feature from behind is no start
    const double value = judge.Objective(start);
    if (value < best) {
      best = value;
      *out = start;
    }
  }
  return std::isfinite(best);
}

Camera Interpolate(const Camera& a, const Camera& b, double t) {
  Camera c;
  c.rotation = QuatLog(Slerp(QuatExp(a.rotation), QuatExp(b.rotation), t));
  c.gamma = (1.0 - t) * a.gamma + t * b.gamma;
  c.root_image = (1.0 - t) * a.root_image + t * b.root_image;
  return c;
}

void FillCameras(std::vector<Camera>* cams, std::vector<char>* has) {
  const int n = static_cast<int>(cams->size());
  std::vector<int> known;
  for (int f = 0; f < n; ++f) {
    if ((*has)[f]) known.push_back(f);
  }
  if (known.empty()) return;
  for (int f = 0; f < n; ++f) {
    if ((*has)[f]) continue;
    auto it = std::lower_bound(known.begin(), known.end(), f);
    if (it == known.begin()) {
      (*cams)[f] = (*cams)[*it];
    } else if (it == known.end()) {
      (*cams)[f] = (*cams)[known.back()];
    } else {
      const int b = *it, a = *(it - 1);
      (*cams)[f] = Interpolate((*cams)[a], (*cams)[b], double(f - a) / double(b - a));
    }
  }
}

}  // namespace motionrecon::internal
