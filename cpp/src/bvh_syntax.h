// Private: the BVH text that the reader (bvh.cc, the MOTION section;
// bvh_hierarchy.cc, the HIERARCHY section) and the writer (bvh_write.cc)
// share: units and limits, number text, the hierarchy's tokens and its parse.
#pragma once

#include <cctype>
#include <charconv>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include "motionrecon/skeleton.h"
#include "motionrecon/status.h"

namespace motionrecon::internal {

constexpr double kDegToRad = kPi / 180.0;
// An offset, a root position or an angle (file units, degrees) beyond this is no motion capture.
constexpr double kMaxValue = 1e7;

// File text quoted in a message: printable ASCII only, at most 40 characters.
inline std::string Quote(std::string_view s) {
  std::string out;
  for (char c : s.substr(0, 40)) out += (c >= 32 && c < 127) ? c : '?';
  if (s.size() > 40) out += "...";
  return out;
}

// Shortest decimal text that reads back to exactly `v`.
std::string Shortest(double v);

// A word of the text and the 1-based line it is on.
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

  Token ExpectWord(const char* word) {
    Token t = Expect(word);
    if (t.text != word) {
      Fail(t.line, "expected '" + std::string(word) + "' but found '" + Quote(t.text) + "'");
    }
    return t;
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

// What the HIERARCHY section declares.
struct Hierarchy {
  std::vector<JointSpec> joints;  // a non-root joint's position channels left out (below)
  std::vector<EndSite> end_sites;
  // Per joint, every channel in the file's order: a row's columns. A non-root joint's
  // position channels are here only; the reader accepts them when they hold the OFFSET.
  std::vector<std::vector<Channel>> file_channels;
  std::vector<int> channel_lines;
  std::vector<int> end_site_count;         // per joint, its End Sites so far
  std::vector<int> offset_lines;           // per joint, the line of its OFFSET
  std::vector<int> end_site_offset_lines;  // per End Site, the line of its OFFSET
};

// Reads the HIERARCHY section (from its first word to the root's closing '}');
// throws FileFormatError naming the line of the first mistake.
Hierarchy ParseHierarchy(Tokenizer& tok);

}  // namespace motionrecon::internal
