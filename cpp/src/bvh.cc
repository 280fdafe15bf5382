#include "motionrecon/bvh.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "motionrecon/status.h"

namespace motionrecon {
namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
constexpr int kMaxDepth = 1000;  // deeper hierarchies are rejected (no skeleton is that deep)
// An offset, a root position or an angle (file units, degrees) beyond this is no motion capture.
constexpr double kMaxValue = 1e7;
// A clip holds at most this many joint rotations (frames x joints): 20 M is 1.5 h of the
// 31-joint CMU skeleton at 120 Hz, about 0.7 GB in memory.
constexpr long kMaxSamples = 20'000'000;

// File text quoted in a message: printable ASCII only, at most 40 characters.
std::string Quote(std::string_view s) {
  std::string out;
  for (char c : s.substr(0, 40)) out += (c >= 32 && c < 127) ? c : '?';
  if (s.size() > 40) out += "...";
  return out;
}

struct Token {
  std::string_view text;
  int line;
};

// Splits the hierarchy into whitespace-separated tokens; braces are tokens
// of their own even when glued to a name.
class Tokenizer {
 public:
  Tokenizer(std::string_view text, const std::string& path) : text_(text), path_(path) {}

  bool Next(Token* t) {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= text_.size()) return false;
    const size_t start = pos_;
    if (text_[pos_] == '{' || text_[pos_] == '}') {
      ++pos_;
    } else {
      while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_])) &&
             text_[pos_] != '{' && text_[pos_] != '}') {
        ++pos_;
      }
    }
    *t = {text_.substr(start, pos_ - start), line_};
    return true;
  }

  Token Expect(const char* what) {
    Token t;
    if (!Next(&t))
      Fail(line_, std::string("the file ends where ") + what + " was expected; the file is truncated");
    return t;
  }

  void ExpectWord(const char* word) {
    Token t = Expect(word);
    if (t.text != word) {
      Fail(t.line, "expected '" + std::string(word) + "' but found '" + Quote(t.text) + "'");
    }
  }

  double Number(const char* what) {
    Token t = Expect(what);
    double v;
    if (!ParseDouble(t.text, &v)) {
      Fail(t.line, std::string(what) + " must be a finite number, found '" + Quote(t.text) + "'");
    }
    if (std::abs(v) > kMaxValue) {
      Fail(t.line, std::string(what) + " is " + Quote(t.text) +
                       "; an offset is at most 1e7 file units from its parent");
    }
    return v;
  }

  [[noreturn]] void Fail(int line, const std::string& message) const {
    throw FileFormatError(path_, line, message);
  }

  // Offset just past the current token and the line there.
  size_t pos() const { return pos_; }
  int line() const { return line_; }

  static bool ParseDouble(std::string_view s, double* v) {
    if (s.size() > 1 && s[0] == '+' && s[1] != '-' && s[1] != '+') s.remove_prefix(1);
    const char* end = s.data() + s.size();
    auto [ptr, ec] = std::from_chars(s.data(), end, *v);
    return ec == std::errc() && ptr == end && std::isfinite(*v);
  }

 private:
  std::string_view text_;
  const std::string& path_;
  size_t pos_ = 0;
  int line_ = 1;
};

struct Hierarchy {
  std::vector<JointSpec> joints;
  std::vector<EndSite> end_sites;
  std::vector<int> channel_lines;
  std::vector<int> end_site_count;  // per joint, its End Sites so far
};

void ParseJoint(Tokenizer& tok, Hierarchy& h, int parent, const Token& name, int depth) {
  if (depth > kMaxDepth) {
    tok.Fail(name.line, "the hierarchy is nested deeper than " + std::to_string(kMaxDepth) +
                            " joints; is a closing '}' missing?");
  }
  if (name.text == "{" || name.text == "}") {
    tok.Fail(name.line, "'" + Quote(name.text) + "' is not a joint name; a name is expected here");
  }
  if (const std::string problem = NameProblem(std::string(name.text)); !problem.empty()) {
    tok.Fail(name.line, "joint '" + Quote(name.text) + "': " + problem);
  }
  if (h.joints.size() >= static_cast<size_t>(kMaxSkeletonJoints)) {
    tok.Fail(name.line, "more than " + std::to_string(kMaxSkeletonJoints) +
                            " joints; no skeleton has that many (is the hierarchy generated wrongly?)");
  }
  const int index = static_cast<int>(h.joints.size());
  h.joints.push_back({std::string(name.text), parent, Vec3(0.0), {}});
  h.channel_lines.push_back(name.line);
  h.end_site_count.push_back(0);
  tok.ExpectWord("{");
  bool has_offset = false, has_channels = false, has_children = false;
  for (;;) {
    Token t = tok.Expect("OFFSET, CHANNELS, JOINT, End Site or '}'");
    if (t.text == "OFFSET") {
      if (has_offset) tok.Fail(t.line, "joint '" + h.joints[index].name + "' has a second OFFSET");
      Vec3 o;
      o.x = tok.Number("OFFSET x");
      o.y = tok.Number("OFFSET y");
      o.z = tok.Number("OFFSET z");
      h.joints[index].offset = o;
      has_offset = true;
    } else if (t.text == "CHANNELS") {
      if (has_channels) tok.Fail(t.line, "joint '" + h.joints[index].name + "' has a second CHANNELS line");
      if (has_children) {
        tok.Fail(t.line, "CHANNELS of joint '" + h.joints[index].name +
                             "' come after its children; put them before the first JOINT");
      }
      has_channels = true;
      Token n = tok.Expect("the channel count");
      int count = -1;
      auto [p, ec] = std::from_chars(n.text.data(), n.text.data() + n.text.size(), count);
      if (ec != std::errc() || p != n.text.data() + n.text.size() || count < 0 || count > 6 ||
          n.text[0] == '-') {
        tok.Fail(n.line, "CHANNELS must be followed by a count from 0 to 6, found '" + Quote(n.text) + "'");
      }
      auto& channels = h.joints[index].channels;
      channels.clear();
      for (int i = 0; i < count; ++i) {
        Token c = tok.Expect("a channel name");
        Channel ch;
        if (!ParseChannelName(std::string(c.text), &ch)) {
          tok.Fail(c.line, "unknown channel '" + Quote(c.text) + "' of joint '" + h.joints[index].name +
                               "'; channels are Xposition Yposition Zposition Xrotation "
                               "Yrotation Zrotation (is the CHANNELS count right?)");
        }
        for (Channel other : channels) {
          if (other == ch) tok.Fail(c.line, "channel " + Quote(c.text) + " is listed twice");
        }
        if (!IsRotation(ch) && parent != -1) {
          tok.Fail(c.line, "joint '" + h.joints[index].name +
                               "' has a position channel; motionrecon supports position "
                               "channels on the root only");
        }
        channels.push_back(ch);
      }
      h.channel_lines[index] = n.line;
    } else if (t.text == "JOINT") {
      has_children = true;
      Token child = tok.Expect("a joint name");
      ParseJoint(tok, h, index, child, depth + 1);
    } else if (t.text == "End") {
      has_children = true;
      tok.ExpectWord("Site");
      tok.ExpectWord("{");
      tok.ExpectWord("OFFSET");
      Vec3 o;
      o.x = tok.Number("OFFSET x");
      o.y = tok.Number("OFFSET y");
      o.z = tok.Number("OFFSET z");
      tok.ExpectWord("}");
      if (h.end_sites.size() >= static_cast<size_t>(kMaxSkeletonJoints)) {
        tok.Fail(t.line,
                 "more than " + std::to_string(kMaxSkeletonJoints) + " End Sites; no skeleton has that many");
      }
      std::string site = h.joints[index].name + "_End";
      const int count = h.end_site_count[index]++;
      if (count > 0) site += std::to_string(count + 1);
      h.end_sites.push_back({site, index, o});
    } else if (t.text == "}") {
      if (!has_offset) tok.Fail(t.line, "joint '" + h.joints[index].name + "' has no OFFSET");
      return;
    } else {
      tok.Fail(t.line,
               "unexpected '" + Quote(t.text) + "'; expected OFFSET, CHANNELS, JOINT, End Site or '}'");
    }
  }
}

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

// Shortest decimal text that reads back to exactly `v`.
std::string Shortest(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest form: at most 24 characters
  if (r.ec != std::errc()) return "?";
  return std::string(buf, r.ptr);
}

// Fixed-point text of v; throws for magnitudes no BVH reader would take.
void AppendFixed(std::string* out, double v, int decimals) {
  char buf[400];  // 309 digits + sign + point + 17 decimals fit
  auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
  if (r.ec != std::errc())
    throw InvalidArgument("FormatBvh: the value " + Shortest(v) + " cannot be written");
  out->append(buf, r.ptr);
}

}  // namespace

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

Motion ParseBvh(std::string_view text_in, const std::string& path, double scale) {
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
  tok.ExpectWord("HIERARCHY");
  Token root_word = tok.Expect("ROOT");
  if (root_word.text != "ROOT") {
    tok.Fail(root_word.line, "expected 'ROOT' but found '" + Quote(root_word.text) + "'");
  }
  Hierarchy h;
  ParseJoint(tok, h, -1, tok.Expect("the root's name"), 0);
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

  // The skeleton in file units decides the scale, then is rebuilt in metres.
  Skeleton file_skeleton = [&] {
    try {
      return Skeleton(h.joints, h.end_sites);
    } catch (const InvalidArgument& e) {
      throw FileFormatError(path, 1, std::string("invalid hierarchy: ") + e.what());
    }
  }();
  if (scale == kAutoScale) {
    try {
      scale = InferBvhScale(file_skeleton);
    } catch (const InvalidArgument& e) {
      throw FileFormatError(path, 1, e.what());
    }
  }
  std::shared_ptr<const Skeleton> skeleton;
  try {
    skeleton = std::make_shared<const Skeleton>(file_skeleton.Scaled(scale).joints(),
                                                file_skeleton.Scaled(scale).end_sites(), scale);
  } catch (const InvalidArgument& e) {
    throw FileFormatError(
        path, 1, std::string("the hierarchy in metres is invalid (") + e.what() + "); check the scale");
  }

  // Column layout of a row.
  const int nj = skeleton->num_joints();
  struct Column {
    int joint;
    Channel channel;
  };
  std::vector<Column> columns;
  for (int j = 0; j < nj; ++j) {
    for (Channel c : skeleton->joint(j).channels) columns.push_back({j, c});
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
    Vec3 root = root_offset;
    size_t c = 0;
    for (int j = 0; j < nj; ++j) {
      int axes[6];
      double angles[6];
      int n = 0;
      for (Channel ch : skeleton->joint(j).channels) {
        const double v = values[c++];
        if (IsRotation(ch)) {
          axes[n] = ChannelAxis(ch);
          angles[n++] = v * kDegToRad;
        } else {
          root[ChannelAxis(ch)] += v * scale;
        }
      }
      rots.push_back(QuatFromAxisAngles(axes, angles, n));
    }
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

Motion ReadBvh(const std::string& path, double scale) {
  const std::string text = ReadFile(path);
  return ParseBvh(text, path, scale);
}

std::string FormatBvh(const Motion& motion, int decimals, EulerBranch branch, double unit_metres) {
  if (decimals < 0 || decimals > 17) throw InvalidArgument("FormatBvh: decimals must be in 0..17");
  if (!(unit_metres >= 0.0) || !std::isfinite(unit_metres)) {
    throw InvalidArgument("FormatBvh: unit must be metres per file unit > 0, or 0 for the skeleton's own");
  }
  const Skeleton& s = motion.skeleton();
  const double unit = unit_metres > 0.0 ? unit_metres : s.file_unit();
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
    offset_line(in + "\t", s.offset(j));
    out += in + "\tCHANNELS " + std::to_string(s.joint(j).channels.size());
    for (Channel c : s.joint(j).channels) out += std::string(" ") + ChannelName(c);
    out += '\n';
    for (int c : children[j]) self(self, c, depth + 1);
    for (int e : ends[j]) {
      out += in + "\tEnd Site\n" + in + "\t{\n";
      offset_line(in + "\t\t", s.end_site(e).offset);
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
  for (int f = 0; f < nf; ++f) {
    bool first = true;
    for (int a = 0; a < 3; ++a) {
      if (!root_axis_written[a] && std::abs(motion.root_position(f)[a] - s.offset(0)[a]) > 1e-9) {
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
      if (!AxisAnglesFromQuat(motion.rotation(f, j), c.axes, c.n, previous, angles)) {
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
          v = (motion.root_position(f)[a] - s.offset(0)[a]) / unit;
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
