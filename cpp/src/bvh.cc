// Reading BVH: the HIERARCHY section (bvh_hierarchy.cc), then the MOTION section (the frame
// count, the frame time and one row of channel values per frame), in metres: the file unit
// is inferred from the rest pose unless given.
#include "motionrecon/bvh.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "bvh_syntax.h"
#include "motionrecon/status.h"

namespace motionrecon {
namespace {

using internal::Hierarchy;
using internal::kDegToRad;
using internal::kMaxValue;
using internal::Quote;
using internal::Shortest;
using internal::Token;
using internal::Tokenizer;

// A clip holds at most this many joint rotations (frames x joints): 20 M is 1.5 h of the
// 31-joint CMU skeleton at 120 Hz, about 0.7 GB in memory.
constexpr long kMaxSamples = 20'000'000;

// Lines of the text after `pos`, with their 1-based numbers.
struct LineCursor {
  std::string_view text;
  size_t pos;
  int line;
  bool Next(std::string_view* out, int* number) {
    while (pos < text.size()) {
      const size_t end = text.find('\n', pos);
      const size_t stop = end == std::string_view::npos ? text.size() : end;
      std::string_view l = text.substr(pos, stop - pos);
      const int n = line;
      pos = stop + 1;
      ++line;
      size_t a = l.find_first_not_of(" \t\r");
      if (a == std::string_view::npos) continue;  // blank line
      *out = l.substr(a);
      *number = n;
      return true;
    }
    return false;
  }
};

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw FileFormatError(path, 0,
                          std::string("cannot open the file (") + std::strerror(errno) + "); check the path");
  }
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

Quat ZUpToYUp() { return glm::angleAxis(-0.5 * kPi, Vec3(1.0, 0.0, 0.0)); }

namespace {

// A rest pose standing along z: more than twice as tall along z as along y.
bool IsZUp(const Skeleton& s) {
  const std::vector<Vec3> rest = s.RestPositions();
  Vec3 lo = rest[0], hi = rest[0];
  for (const Vec3& p : rest) lo = glm::min(lo, p), hi = glm::max(hi, p);
  const Vec3 extent = hi - lo;
  return extent.z > 2.0 * extent.y && extent.z > 0.0;
}

}  // namespace

// The longest OFFSET a person's skeleton has, in metres (the tallest rest pose InferBvhScale
// takes): longer ones are refused.
constexpr double kLongestOffsetMetres = 2.5;

double InferBvhScale(const Skeleton& s) {
  // The unit in which the rest pose is a person's height, 1.0 .. 2.5 m: what the file is, not
  // what its joint names suggest (a CMU skeleton written in cm or m reads back in cm or m).
  const std::vector<Vec3> rest = s.RestPositions();
  double lo = rest[0].y, hi = rest[0].y;
  for (const Vec3& p : rest) lo = std::min(lo, p.y), hi = std::max(hi, p.y);
  const double h = hi - lo;
  const double tall_lo = 1.0, tall_hi = 2.5;  // metres
  // CMU's own unit first for CMU joint names (its range overlaps the inches' for 1.0-1.1 m).
  if (IsCmuSkeleton(s) && h >= tall_lo / kCmuUnitMetres && h <= tall_hi / kCmuUnitMetres)
    return kCmuUnitMetres;
  struct Unit {
    double metres;
  };
  static const Unit kUnits[] = {{0.001}, {0.01}, {0.0254}, {1.0}};  // mm, cm, inches, m
  for (const Unit& u : kUnits) {
    if (h >= tall_lo / u.metres && h <= tall_hi / u.metres) return u.metres;
  }
  throw InvalidArgument(
      "cannot infer the length unit: the rest pose is " + Shortest(h) +
      " file units tall, which fits none of m, cm, mm, inches or CMU units for an adult; "
      "give the scale (metres per file unit: --scale on the command line, scale= in Python)");
}

Motion ParseBvh(std::string_view text_in, const std::string& path, double scale, UpAxis up) {
  if (!(scale >= 0.0) || !std::isfinite(scale)) {
    throw InvalidArgument(
        "BVH scale must be a positive number of metres per file unit "
        "(or 0 to infer it), got " +
        Shortest(scale));
  }
  // Old Mac files end lines with CR alone: read them as LF.
  std::string cr_text;
  std::string_view text = text_in;
  if (text.find('\n') == std::string_view::npos && text.find('\r') != std::string_view::npos) {
    cr_text.assign(text);
    std::replace(cr_text.begin(), cr_text.end(), '\r', '\n');
    text = cr_text;
  }
  Tokenizer tok(text, path);
  Hierarchy h = ParseHierarchy(tok);
  Token motion_word;
  if (!tok.Next(&motion_word)) {
    tok.Fail(tok.line(), "the file has no MOTION section after the hierarchy; it is truncated");
  }
  if (motion_word.text != "MOTION") {
    tok.Fail(motion_word.line,
             "expected 'MOTION' after the hierarchy but found '" + Quote(motion_word.text) + "'");
  }
  tok.ExpectWord("Frames:");
  const Token frames_token = tok.Expect("the frame count");
  long frames = -1;
  {
    auto [p, ec] = std::from_chars(frames_token.text.data(),
                                   frames_token.text.data() + frames_token.text.size(), frames);
    if (ec != std::errc() || p != frames_token.text.data() + frames_token.text.size() || frames < 1) {
      tok.Fail(frames_token.line,
               "'Frames:' must be followed by a frame count >= 1, found '" + Quote(frames_token.text) + "'");
    }
  }
  tok.ExpectWord("Frame");
  tok.ExpectWord("Time:");
  const Token ft = tok.Expect("the frame time");
  double frame_time;
  if (!Tokenizer::ParseDouble(ft.text, &frame_time) || !(frame_time >= 1e-9) || frame_time > 1e6) {
    tok.Fail(ft.line, "'Frame Time:' must be a number of seconds between 1e-9 and 1e6, found '" +
                          Quote(ft.text) + "'");
  }
  {
    // Nothing else may follow on the Frame Time line.
    const size_t end = text.find('\n', tok.pos());
    const std::string_view rest =
        text.substr(tok.pos(), end == std::string_view::npos ? std::string_view::npos : end - tok.pos());
    if (rest.find_first_not_of(" \t\r") != std::string_view::npos) {
      tok.Fail(ft.line, "unexpected text after the frame time: '" + Quote(rest) + "'");
    }
  }

  // The skeleton in file units decides the up axis and the scale, then is rebuilt in metres.
  auto build = [&] {
    try {
      return Skeleton(h.joints, h.end_sites);
    } catch (const InvalidArgument& e) {
      throw FileFormatError(path, 1, std::string("invalid hierarchy: ") + e.what());
    }
  };
  Skeleton as_read = build();
  const bool z_up = up == UpAxis::kAuto ? IsZUp(as_read) : up == UpAxis::kZ;
  const Quat turn = ZUpToYUp();
  std::vector<Vec3> file_offsets;  // in the file's axes: what held position channels repeat
  for (const JointSpec& j : h.joints) file_offsets.push_back(j.offset);
  if (z_up) {
    for (JointSpec& j : h.joints) j.offset = Rotate(turn, j.offset);
    for (EndSite& e : h.end_sites) e.offset = Rotate(turn, e.offset);
  }
  const Skeleton file_skeleton = z_up ? build() : std::move(as_read);  // (rebuilt only when turned)
  if (scale == kAutoScale) {
    try {
      scale = InferBvhScale(file_skeleton);
    } catch (const InvalidArgument& e) {
      throw FileFormatError(path, 1, e.what());
    }
    // No bone of a person is longer than a person is tall: an OFFSET that long in the unit the
    // rest pose's height gave is a typo, and the motion read with it would be silently wrong. (A
    // scale given is the caller's: a rig is also read at 1 m per unit to look at its names.)
    auto check = [&](const Vec3& offset, const std::string& name, int line) {
      const double metres = glm::length(offset) * scale;
      if (metres > kLongestOffsetMetres) {
        throw FileFormatError(path, line,
                              "the OFFSET of " + name + " is " + Shortest(metres) + " m long (" +
                                  Shortest(glm::length(offset)) + " file units at " + Shortest(scale) +
                                  " m each, the unit the rest pose's height gives), longer than a person "
                                  "is tall; check its numbers, or give the scale (--scale on the command "
                                  "line, scale= in Python)");
      }
    };
    for (size_t j = 1; j < h.joints.size(); ++j)
      check(h.joints[j].offset, "joint '" + h.joints[j].name + "'", h.offset_lines[j]);
    for (size_t e = 0; e < h.end_sites.size(); ++e)
      check(h.end_sites[e].offset, "the End Site of '" + h.joints[h.end_sites[e].parent].name + "'",
            h.end_site_offset_lines[e]);
  }
  std::shared_ptr<const Skeleton> skeleton;
  try {
    skeleton = std::make_shared<const Skeleton>(
        Skeleton(file_skeleton.Scaled(scale).joints(), file_skeleton.Scaled(scale).end_sites(), scale)
            .WithFileZUp(z_up));
  } catch (const InvalidArgument& e) {
    throw FileFormatError(
        path, 1, std::string("the hierarchy in metres is invalid (") + e.what() + "); check the scale");
  }

  // Column layout of a row (the file's channels: a non-root joint's position channels too).
  const int nj = skeleton->num_joints();
  struct Column {
    int joint;
    Channel channel;
    bool held;  // a non-root joint's position channel: must hold the OFFSET
  };
  std::vector<Column> columns;
  double largest_offset = 0.0;
  for (int j = 0; j < nj; ++j) {
    for (Channel c : h.file_channels[j]) columns.push_back({j, c, j > 0 && !IsRotation(c)});
    for (int a = 0; a < 3; ++a) largest_offset = std::max(largest_offset, std::abs(file_offsets[j][a]));
  }
  // A held channel may differ from its OFFSET by float printing, not by a motion: 1e-4 of the
  // joint's own OFFSET (of a thousandth of the largest one for a joint at its parent's place).
  std::vector<double> held_tolerance(nj);
  for (int j = 0; j < nj; ++j) {
    const Vec3& o = file_offsets[j];
    const double own = std::max({std::abs(o.x), std::abs(o.y), std::abs(o.z)});
    held_tolerance[j] = 1e-4 * std::max({own, 1e-3 * largest_offset, 1e-12});
  }
  const size_t width = columns.size();
  if (frames > kMaxSamples / nj) {
    tok.Fail(frames_token.line, "'Frames: " + std::to_string(frames) + "' with " + std::to_string(nj) +
                                    " joints is more than a clip may hold (" + std::to_string(kMaxSamples) +
                                    " joint rotations); cut the file into parts");
  }
  if (width == 0) {
    // No channels: the rows are empty, but each still ends a line; a count the file's lines
    // cannot hold is wrong (and must not cost memory).
    const size_t eol = text.find('\n', tok.pos());  // the end of the Frame Time line
    const size_t from = eol == std::string_view::npos ? text.size() : eol + 1;
    const long line_ends = static_cast<long>(std::count(text.begin() + from, text.end(), '\n'));
    if (frames > line_ends + 1) {
      tok.Fail(frames_token.line, "'Frames: " + std::to_string(frames) +
                                      "' but the hierarchy has no channels and " + std::to_string(line_ends) +
                                      " lines follow; fix the frame count");
    }
  }

  // Grown row by row: a header claiming many frames costs nothing until they are there.
  std::vector<Vec3> roots;
  std::vector<Quat> rots;
  std::vector<double> values(width);
  LineCursor lines{text, tok.pos(), tok.line()};
  // The cursor starts on the Frame Time line; skip its remainder.
  {
    const size_t end = text.find('\n', lines.pos);
    lines.pos = end == std::string_view::npos ? text.size() : end + 1;
    lines.line = ft.line + 1;
  }
  const Vec3 root_offset = skeleton->offset(0);
  int last_line = ft.line;
  for (long f = 0; f < frames; ++f) {
    std::string_view row;
    int number = last_line;
    if (width == 0) {
      // No channels: every frame is the rest pose and its row is empty.
      roots.push_back(root_offset);
      rots.insert(rots.end(), nj, IdentityQuat());
      continue;
    }
    if (!lines.Next(&row, &number)) {
      throw FileFormatError(path, last_line,
                            "the file ends after " + std::to_string(f) + " of " + std::to_string(frames) +
                                " frames ('Frames:' at line " + std::to_string(frames_token.line) +
                                "); the file is truncated or 'Frames:' is wrong");
    }
    last_line = number;
    size_t count = 0;
    size_t p = 0;
    while (p < row.size()) {
      while (p < row.size() && (row[p] == ' ' || row[p] == '\t' || row[p] == '\r')) ++p;
      if (p >= row.size()) break;
      size_t q = p;
      while (q < row.size() && row[q] != ' ' && row[q] != '\t' && row[q] != '\r') ++q;
      const std::string_view item = row.substr(p, q - p);
      if (count < width) {
        if (!Tokenizer::ParseDouble(item, &values[count]) || std::abs(values[count]) > kMaxValue) {
          const Column& c = columns[count];
          throw FileFormatError(
              path, number,
              "frame " + std::to_string(f) + ", value " + std::to_string(count + 1) + " (" +
                  skeleton->joint_name(c.joint) + " " + ChannelName(c.channel) + ") is '" + Quote(item) +
                  "', not a finite number of at most 1e7 (file units or degrees); fix or remove this frame");
        }
      }
      ++count;
      p = q;
    }
    if (count != width) {
      throw FileFormatError(path, number,
                            "frame " + std::to_string(f) + " has " + std::to_string(count) +
                                " values but the hierarchy declares " + std::to_string(width) +
                                " channels; the row or the CHANNELS lines are wrong");
    }
    Vec3 moved(0.0);  // the root's position channels, metres, in the file's axes
    size_t c = 0;
    for (int j = 0; j < nj; ++j) {
      int axes[6];
      double angles[6];
      int n = 0;
      for (Channel ch : h.file_channels[j]) {
        const double v = values[c++];
        if (columns[c - 1].held) {
          const double offset = file_offsets[j][ChannelAxis(ch)];
          if (std::abs(v - offset) > held_tolerance[j]) {
            throw FileFormatError(
                path, number,
                "frame " + std::to_string(f) + ": joint '" + skeleton->joint_name(j) + "' " +
                    ChannelName(ch) + " is " + Quote(std::to_string(v)) + ", not its OFFSET " +
                    std::to_string(offset) +
                    ": the file moves a joint other than the root, which motionrecon's skeletons (rotations "
                    "below the root) cannot hold; export the clip with rotation channels below the root");
          }
        } else if (IsRotation(ch)) {
          axes[n] = ChannelAxis(ch);
          angles[n++] = v * kDegToRad;
        } else {
          moved[ChannelAxis(ch)] += v * scale;
        }
      }
      const Quat q = QuatFromAxisAngles(axes, angles, n);
      rots.push_back(z_up ? turn * q * glm::conjugate(turn) : q);
    }
    const Vec3 root = root_offset + (z_up ? Rotate(turn, moved) : moved);
    if (!std::isfinite(root.x) || !std::isfinite(root.y) || !std::isfinite(root.z)) {
      throw FileFormatError(
          path, number,
          "frame " + std::to_string(f) + ": the root position overflows in metres; check the scale");
    }
    roots.push_back(root);
  }
  std::string_view extra;
  int extra_line;
  if (lines.Next(&extra, &extra_line)) {
    throw FileFormatError(path, extra_line,
                          "the file has more rows than 'Frames: " + std::to_string(frames) + "' (line " +
                              std::to_string(frames_token.line) +
                              "); fix the frame count or remove the extra rows");
  }
  try {
    return Motion(skeleton, frame_time, std::move(roots), std::move(rots));
  } catch (const InvalidArgument& e) {
    throw FileFormatError(path, frames_token.line, e.what());
  }
}

Motion ReadBvh(const std::string& path, double scale, UpAxis up) {
  const std::string text = ReadFile(path);
  return ParseBvh(text, path, scale, up);
}

}  // namespace motionrecon
