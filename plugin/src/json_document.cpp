#include "json_document.h"

#include <algorithm>
#include <functional>
#include <set>
#include <utility>
#include <vector>

namespace formations::scenario::detail {
namespace {

constexpr std::size_t kMaxDepth = 64;    // arrays and objects inside each other; a scenario needs 4

// Converts the parser's byte count (characters read, the last being the offending one) to a
// 1-based line and column.
std::pair<std::size_t, std::size_t> lineColumn(const std::string& text, std::size_t byte) {
  const std::size_t at = std::min(byte > 0 ? byte - 1 : 0, text.size());
  std::size_t line = 1, lineStart = 0;
  for (std::size_t k = 0; k < at; ++k)
    if (text[k] == '\n') {
      ++line;
      lineStart = k + 1;
    }
  return {line, at - lineStart + 1};
}

// nlohmann's what() without its "[json.exception.parse_error.101] parse error at ...: " prefix.
std::string parserDetail(const char* what) {
  std::string s = what;
  const std::size_t p = s.find("parse error");
  if (p != std::string::npos) {
    const std::size_t colon = s.find(": ", p);
    if (colon != std::string::npos) return s.substr(colon + 2);
  }
  const std::size_t bracket = s.find("] ");
  return bracket != std::string::npos ? s.substr(bracket + 2) : s;
}

// Tracks the JSON path while nlohmann parses, to reject duplicate keys (nlohmann silently keeps
// the last one) and to say where a syntax or number-range error happened.
class PathTracker {
 public:
  explicit PathTracker(std::string file) : file_(std::move(file)) {}

  bool operator()(int /*depth*/, Json::parse_event_t event, Json& parsed) {
    using E = Json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start: {
        // Before anything deeper is built: a deep document costs the parser memory and the
        // copies stack, and no scenario needs more than a few levels.
        if (frames_.size() >= kMaxDepth)
          raise(file_, shown(childPath()),
                "arrays and objects nested more than " + std::to_string(kMaxDepth) +
                    " levels deep (a scenario needs at most 4; is a bracket unclosed?)");
        std::string path = childPath();
        if (!frames_.empty()) frames_.back().pendingKey = false;
        frames_.push_back({event == E::object_start, std::move(path), {}, {}, 0, false});
        break;
      }
      case E::key: {
        Frame& f = frames_.back();
        f.key = parsed.get<std::string>();
        f.pendingKey = true;
        if (!f.keys.insert(f.key).second)
          raise(file_, shown(join(f.path, f.key.empty() ? "\"\"" : f.key)),
                "duplicate key (each key may appear once per object)");
        break;
      }
      case E::object_end:
      case E::array_end:
        frames_.pop_back();
        elementDone();
        break;
      case E::value:
        elementDone();
        break;
    }
    return true;
  }

  // The value being parsed when the parser stopped, as a JSON path: the member after the last
  // key, the next array element, or the innermost open container.
  std::string where() const {
    if (frames_.empty()) return kRootPath;
    const Frame& f = frames_.back();
    if (f.object) return shown(f.pendingKey ? join(f.path, f.key) : f.path);
    return index(f.path, f.count);
  }

 private:
  struct Frame {
    bool object = false;
    std::string path, key;
    std::set<std::string> keys;
    std::size_t count = 0;    // elements completed, for arrays
    bool pendingKey = false;  // a key was read and its value not yet
  };
  std::string childPath() const {
    if (frames_.empty()) return "";
    const Frame& f = frames_.back();
    return f.object ? join(f.path, f.key) : index(f.path, f.count);
  }
  void elementDone() {
    if (frames_.empty()) return;
    Frame& f = frames_.back();
    if (f.object)
      f.pendingKey = false;
    else
      ++f.count;
  }

  std::string file_;
  std::vector<Frame> frames_;
};

}  // namespace

Json parseDocument(const std::string& text, const std::string& fileName) {
  // Text the JSON parser would call "invalid literal" or "unexpected end of input".
  const auto* bytes = reinterpret_cast<const unsigned char*>(text.data());
  if (text.size() >= 2 && ((bytes[0] == 0xff && bytes[1] == 0xfe) || (bytes[0] == 0xfe && bytes[1] == 0xff) ||
                           (bytes[0] != 0 && bytes[1] == 0) || (bytes[0] == 0 && bytes[1] != 0)))
    raise(fileName, "(file)", "is UTF-16 (or UTF-32) encoded; a scenario is UTF-8 JSON text: save it as UTF-8");
  if (const std::size_t nul = text.find('\0'); nul != std::string::npos) {
    const auto [line, column] = lineColumn(text, nul + 1);
    raise(fileName, "(file)", "has a NUL byte at line " + std::to_string(line) + ", column " + std::to_string(column) +
                                  " (byte " + std::to_string(nul) + "); a scenario is UTF-8 JSON text");
  }
  PathTracker tracker(fileName);
  Json root;
  try {
    root = Json::parse(text, std::ref(tracker), /*allow_exceptions=*/true, /*ignore_comments=*/false);
  } catch (const Json::parse_error& e) {
    const auto [line, column] = lineColumn(text, e.byte);
    raise(fileName, tracker.where(),
                        "JSON syntax error at line " + std::to_string(line) + ", column " + std::to_string(column) + ": " +
                            parserDetail(e.what()));
  } catch (const Json::exception& e) {
    // e.g. out_of_range 406, a number too large for a double ("1e400")
    raise(fileName, tracker.where(), std::string("invalid JSON: ") + parserDetail(e.what()));
  }
  return root;
}

}  // namespace formations::scenario::detail
