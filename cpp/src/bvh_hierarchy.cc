// The HIERARCHY section of a BVH file: joints, their offsets and channels,
// and End Sites, nested in braces.
#include <string>

#include "bvh_syntax.h"

namespace motionrecon::internal {
namespace {

constexpr int kMaxDepth = 1000;  // deeper hierarchies are rejected (no skeleton is that deep)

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
  h.file_channels.emplace_back();
  h.channel_lines.push_back(name.line);
  h.end_site_count.push_back(0);
  h.offset_lines.push_back(name.line);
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
      h.offset_lines[index] = t.line;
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
      auto& channels = h.file_channels[index];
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
        channels.push_back(ch);
        // A non-root joint's position channel is not the skeleton's: the rows must hold
        // the joint's OFFSET in it (Bandai-Namco's files), checked while they are read.
        if (IsRotation(ch) || parent == -1) h.joints[index].channels.push_back(ch);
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
      const int offset_line = tok.ExpectWord("OFFSET").line;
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
      h.end_site_offset_lines.push_back(offset_line);
    } else if (t.text == "}") {
      if (!has_offset) tok.Fail(t.line, "joint '" + h.joints[index].name + "' has no OFFSET");
      return;
    } else {
      tok.Fail(t.line,
               "unexpected '" + Quote(t.text) + "'; expected OFFSET, CHANNELS, JOINT, End Site or '}'");
    }
  }
}

}  // namespace

Hierarchy ParseHierarchy(Tokenizer& tok) {
  tok.ExpectWord("HIERARCHY");
  Token root_word = tok.Expect("ROOT");
  if (root_word.text != "ROOT") {
    tok.Fail(root_word.line, "expected 'ROOT' but found '" + Quote(root_word.text) + "'");
  }
  Hierarchy h;
  ParseJoint(tok, h, -1, tok.Expect("the root's name"), 0);
  return h;
}

}  // namespace motionrecon::internal
