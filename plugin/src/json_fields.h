#pragma once
// Field readers for a parsed scenario document: each checks one value's type and range and
// fails with a ScenarioError naming the file, the value's JSON path and what would be valid.
#include <formations/scenario/scenario.h>

#include <nlohmann/json.hpp>

#include <cstddef>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

namespace formations::scenario::detail {

// Ordered, so that vehicle types and formations keep the order of the file.
using Json = nlohmann::ordered_json;

/// The path shown for the document itself.
constexpr const char* kRootPath = "(root)";

/// `path.key`, or `key` at the root.
inline std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }
/// `path[i]`.
inline std::string index(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }
/// `path`, or kRootPath for the root.
inline std::string shown(const std::string& path) { return path.empty() ? kRootPath : path; }

/// Throws ScenarioError(file, path, message), each with its control characters escaped so that
/// every error is one line.
[[noreturn]] void raise(const std::string& file, const std::string& path, const std::string& message);

/// `v` with 17 significant digits, for messages.
std::string num(double v);

/// What a value is, for "got ..." in messages.
std::string describe(const Json& j);

/// What a value is where a whole number is wanted: says why 2.0 or 1e3 is not one, and when a
/// number is beyond every integer (the parser then keeps it as a double).
std::string describeInteger(const Json& j);

/// Reads values of the document of `file`; every accessor checks type and range, `what` names
/// the value and its unit in the message.
class FieldReader {
 public:
  explicit FieldReader(std::string file) : file_(std::move(file)) {}

  /// Throws the ScenarioError of the value at `path`.
  [[noreturn]] void fail(const std::string& path, const std::string& message) const;

  /// Checks that `j` is an object whose keys are all in required ∪ optional and that every
  /// required key is present. Unknown keys are reported first: a misspelt key is both.
  void keys(const Json& j, const std::string& path, std::initializer_list<const char*> required,
            std::initializer_list<const char*> optional = {}) const;

  /// A finite number.
  double number(const Json& j, const std::string& path, const std::string& what) const;
  /// A finite number > 0.
  double positive(const Json& j, const std::string& path, const std::string& what) const;
  /// A finite number >= 0.
  double nonNegative(const Json& j, const std::string& path, const std::string& what) const;
  /// An integer that fits in an int; `range` says which would be valid (e.g. "[0, 256] (threads)"),
  /// checked by checkSpec with the rest of the team.
  int integer(const Json& j, const std::string& path, const std::string& range) const;
  /// A non-empty string.
  std::string string(const Json& j, const std::string& path, const std::string& what) const;
  /// true or false.
  bool boolean(const Json& j, const std::string& path, const std::string& what) const;
  /// An array, non-empty when `nonEmpty`.
  const Json& array(const Json& j, const std::string& path, const std::string& what, bool nonEmpty) const;
  /// A fixed-size array of `n` numbers such as [x, y, heading], element k named names[k].
  std::vector<double> tuple(const Json& j, const std::string& path, std::size_t n, const std::string& what,
                            std::initializer_list<const char*> names) const;

 protected:
  std::string file_;
};

}  // namespace formations::scenario::detail
