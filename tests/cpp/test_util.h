// Helpers shared by the C++ tests.
#pragma once

#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "motionrecon/rotation.h"

namespace motionrecon::testing {

inline std::string DataPath(const std::string& name) {
  return std::string(MOTIONRECON_DATA_DIR) + "/mocap/" + name;
}
inline std::string FixturePath(const std::string& name) {
  return std::string(MOTIONRECON_FIXTURE_DIR) + "/" + name;
}
inline std::string TmpPath(const std::string& name) { return std::string(MOTIONRECON_TMP_DIR) + "/" + name; }

inline const std::vector<std::string>& ShippedClips() {
  static const std::vector<std::string> clips = {"cmu_01_01_forward_jumps.bvh", "cmu_10_01_soccer_kick.bvh",
                                                 "cmu_10_02_soccer_kick.bvh", "cmu_10_04_walk.bvh",
                                                 "cmu_10_05_soccer_kick.bvh"};
  return clips;
}

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The numbers of the MOTION rows of BVH text, read without the library.
inline std::vector<std::vector<double>> RawRows(const std::string& text) {
  std::istringstream in(text.substr(text.find("Frame Time:")));
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::istringstream l(line);
    std::vector<double> row;
    double v;
    while (l >> v) row.push_back(v);
    if (!row.empty()) rows.push_back(row);
  }
  return rows;
}

inline Vec3 RandomVector(std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  return scale * Vec3(u(rng), u(rng), u(rng));
}

inline Quat RandomQuat(std::mt19937& rng) {
  std::normal_distribution<double> n;
  return glm::normalize(Quat(n(rng), n(rng), n(rng), n(rng)));
}

// Same rotation (q ~ -q).
inline double RotationDistance(const Quat& a, const Quat& b) {
  return std::min(glm::length(glm::vec<4, double>(a.w - b.w, a.x - b.x, a.y - b.y, a.z - b.z)),
                  glm::length(glm::vec<4, double>(a.w + b.w, a.x + b.x, a.y + b.y, a.z + b.z)));
}

}  // namespace motionrecon::testing
