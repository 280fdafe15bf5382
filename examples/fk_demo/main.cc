// Loads a BVH clip and prints its skeleton size and the world position of
// every End Site at the clip's middle frame.
#include <cstdio>

#include "motionrecon/bvh.h"
#include "motionrecon/forward_kinematics.h"
#include "motionrecon/status.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fk_demo clip.bvh\n");
    return 2;
  }
  try {
    const motionrecon::Motion motion = motionrecon::ReadBvh(argv[1]);
    const motionrecon::Skeleton& s = motion.skeleton();
    std::printf("joints: %d  end sites: %d  points: %d  dof: %d  frames: %d  fps: %.3f\n", s.num_joints(),
                s.num_end_sites(), s.num_points(), s.dof_map().num_dofs(), motion.num_frames(), motion.fps());
    motionrecon::FkWorkspace ws(s);
    const int f = motion.num_frames() / 2;
    motionrecon::ForwardKinematics(s, motion.root_position(f), motion.frame_rotations(f), &ws);
    for (int e = 0; e < s.num_end_sites(); ++e) {
      const motionrecon::Vec3& p = ws.positions[s.num_joints() + e];
      std::printf("%-20s %8.4f %8.4f %8.4f m\n", s.end_site(e).name.c_str(), p.x, p.y, p.z);
    }
  } catch (const motionrecon::Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
