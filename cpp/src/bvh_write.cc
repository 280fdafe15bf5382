// Writing BVH: the hierarchy in the skeleton's file unit (or a given one) and
// one row of channel values per frame, Euler angles on the chosen branch.
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "bvh_syntax.h"
#include "motionrecon/bvh.h"
#include "motionrecon/status.h"

namespace motionrecon {
namespace internal {

std::string Shortest(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest form: at most 24 characters
  if (r.ec != std::errc()) return "?";
  return std::string(buf, r.ptr);
}

}  // namespace internal
namespace {

using internal::kDegToRad;
using internal::Shortest;

// Fixed-point text of v; throws for magnitudes no BVH reader would take.
void AppendFixed(std::string* out, double v, int decimals) {
  char buf[400];  // 309 digits + sign + point + 17 decimals fit
  auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
  if (r.ec != std::errc())
    throw InvalidArgument("FormatBvh: the value " + Shortest(v) + " cannot be written");
  // A value that prints as zero prints without a sign ("-0.000000" was a rounding's sign).
  const char* from = buf;
  if (buf[0] == '-' && std::all_of(buf + 1, r.ptr, [](char c) { return c == '0' || c == '.'; })) ++from;
  out->append(from, static_cast<size_t>(r.ptr - from));
}

}  // namespace

std::string FormatBvh(const Motion& motion, int decimals, EulerBranch branch, double unit_metres) {
  if (decimals < 0 || decimals > 17) throw InvalidArgument("FormatBvh: decimals must be in 0..17");
  if (!(unit_metres >= 0.0) || !std::isfinite(unit_metres)) {
    throw InvalidArgument("FormatBvh: unit must be metres per file unit > 0, or 0 for the skeleton's own");
  }
  const Skeleton& s = motion.skeleton();
  const double unit = unit_metres > 0.0 ? unit_metres : s.file_unit();
  // A Z-up file's skeleton was turned Y-up when read: turned back here.
  const Quat back = s.file_z_up() ? glm::conjugate(ZUpToYUp()) : IdentityQuat();
  auto file_axes = [&](const Vec3& v) { return s.file_z_up() ? Rotate(back, v) : v; };
  std::string out = "HIERARCHY\n";
  std::vector<std::vector<int>> children(s.num_joints());
  std::vector<std::vector<int>> ends(s.num_joints());
  for (int j = 1; j < s.num_joints(); ++j) children[s.parent(j)].push_back(j);
  for (int e = 0; e < s.num_end_sites(); ++e) ends[s.end_site(e).parent].push_back(e);
  auto offset_line = [&](const std::string& indent, const Vec3& o) {
    out += indent + "OFFSET ";
    AppendFixed(&out, o.x / unit, decimals);
    out += ' ';
    AppendFixed(&out, o.y / unit, decimals);
    out += ' ';
    AppendFixed(&out, o.z / unit, decimals);
    out += '\n';
  };
  // Joints are written depth-first; a parent-before-child order that is not
  // depth-first is re-ordered, so rows follow the written order.
  std::vector<int> order;
  auto write = [&](auto&& self, int j, int depth) -> void {
    order.push_back(j);
    const std::string in(depth, '\t');
    out += in + (j == 0 ? "ROOT " : "JOINT ") + s.joint_name(j) + "\n" + in + "{\n";
    offset_line(in + "\t", file_axes(s.offset(j)));
    out += in + "\tCHANNELS " + std::to_string(s.joint(j).channels.size());
    for (Channel c : s.joint(j).channels) out += std::string(" ") + ChannelName(c);
    out += '\n';
    for (int c : children[j]) self(self, c, depth + 1);
    for (int e : ends[j]) {
      out += in + "\tEnd Site\n" + in + "\t{\n";
      offset_line(in + "\t\t", file_axes(s.end_site(e).offset));
      out += in + "\t}\n";
    }
    out += in + "}\n";
  };
  write(write, 0, 0);

  const int nf = motion.num_frames();
  out += "MOTION\nFrames: " + std::to_string(nf) + "\nFrame Time: " + Shortest(motion.frame_time()) + "\n";
  // Per joint: the rotation axes and the previous frame's angles.
  struct JointChannels {
    int axes[3];
    int n = 0;
    double previous[3] = {0.0, 0.0, 0.0};
  };
  std::vector<JointChannels> jc(s.num_joints());
  for (int j = 0; j < s.num_joints(); ++j) {
    for (Channel c : s.joint(j).channels) {
      if (!IsRotation(c)) continue;
      if (jc[j].n == 3)
        throw InvalidArgument("FormatBvh: joint '" + s.joint_name(j) + "' has more than 3 rotation channels");
      jc[j].axes[jc[j].n++] = ChannelAxis(c);
    }
  }
  bool root_axis_written[3] = {false, false, false};
  for (Channel c : s.joint(0).channels) {
    if (!IsRotation(c)) root_axis_written[ChannelAxis(c)] = true;
  }
  out.reserve(out.size() + static_cast<size_t>(nf) * (s.num_joints() * 3 + 3) * (decimals + 6));
  const Vec3 root_offset = file_axes(s.offset(0));
  for (int f = 0; f < nf; ++f) {
    bool first = true;
    const Vec3 root = file_axes(motion.root_position(f));
    for (int a = 0; a < 3; ++a) {
      if (!root_axis_written[a] && std::abs(root[a] - root_offset[a]) > 1e-9) {
        throw InvalidArgument("FormatBvh: frame " + std::to_string(f) + ": the root moves along " +
                              std::string(1, "xyz"[a]) + " but has no " + std::string(1, "XYZ"[a]) +
                              "position channel to hold it");
      }
    }
    for (int j : order) {
      JointChannels& c = jc[j];
      double angles[3];
      const bool continuous =
          branch == EulerBranch::kContinuous || (branch == EulerBranch::kContinuousRoot && j == 0);
      const double* previous = (f > 0 && continuous) ? c.previous : nullptr;
      const Quat q =
          s.file_z_up() ? back * motion.rotation(f, j) * glm::conjugate(back) : motion.rotation(f, j);
      if (!AxisAnglesFromQuat(q, c.axes, c.n, previous, angles)) {
        throw InvalidArgument("FormatBvh: frame " + std::to_string(f) + ": the rotation of joint '" +
                              s.joint_name(j) + "' cannot be written with its " + std::to_string(c.n) +
                              " rotation channels");
      }
      int r = 0;
      for (Channel ch : s.joint(j).channels) {
        double v;
        if (IsRotation(ch)) {
          c.previous[r] = angles[r];
          v = angles[r++] / kDegToRad;
        } else {
          const int a = ChannelAxis(ch);
          v = (root[a] - root_offset[a]) / unit;
        }
        if (!first) out += ' ';
        first = false;
        AppendFixed(&out, v, decimals);
      }
    }
    out += '\n';
  }
  return out;
}

void WriteBvh(const Motion& motion, const std::string& path, int decimals, EulerBranch branch, double unit) {
  const std::string text = FormatBvh(motion, decimals, branch, unit);  // may throw: nothing written yet
  std::string tmpl = path + ".tmp.XXXXXX";
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = mkstemp(name.data());
  if (fd < 0) {
    throw FileFormatError(path, 0,
                          std::string("cannot create a file next to it (") + std::strerror(errno) +
                              "); check that the folder exists and is writable");
  }
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = write(fd, text.data() + done, text.size() - done);
    if (n <= 0) {
      const int err = errno;
      close(fd);
      std::remove(name.data());
      throw FileFormatError(path, 0,
                            std::string("writing failed (") + std::strerror(err) + "); check the free space");
    }
    done += static_cast<size_t>(n);
  }
  fchmod(fd, 0644);
  if (close(fd) != 0 || std::rename(name.data(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(name.data());
    throw FileFormatError(path, 0, std::string("cannot replace the file (") + std::strerror(err) + ")");
  }
}

}  // namespace motionrecon
