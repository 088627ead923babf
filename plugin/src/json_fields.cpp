#include "json_fields.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <utility>

namespace formations::scenario::detail {

namespace {

// Control characters (from keys or string values in the file) escaped, so that every error is
// one line.
std::string oneLine(const std::string& s) {
  std::string out;
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u != 0x7f) {
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", u);
      out += buf;
    }
  }
  return out;
}

// Levenshtein distance, for "did you mean" on unknown keys.
std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

}  // namespace

void raise(const std::string& file, const std::string& path, const std::string& message) {
  throw ScenarioError(oneLine(file), oneLine(path), oneLine(message));
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string describe(const Json& j) {
  if (j.is_string()) {
    std::string s = j.get<std::string>();
    if (s.size() > 40) s = s.substr(0, 37) + "...";
    return "string \"" + s + "\"";
  }
  if (j.is_number()) return "number " + num(j.get<double>());
  if (j.is_boolean()) return j.get<bool>() ? "true" : "false";
  return j.type_name();
}

std::string describeInteger(const Json& j) {
  if (!j.is_number_float()) return describe(j);
  const double v = j.get<double>();
  if (std::isfinite(v) && v == std::floor(v)) {
    if (std::abs(v) >= 18446744073709551616.0) {
      char digits[48];
      std::snprintf(digits, sizeof digits, std::abs(v) < 1e30 ? "%.0f" : "%.17g", v);
      return std::string("number ") + digits + ", beyond the largest integer 18446744073709551615";
    }
    return "number " + num(v) + " written with a decimal point or an exponent (write it as " + num(v) + ")";
  }
  return describe(j);
}

void FieldReader::fail(const std::string& path, const std::string& message) const {
  raise(file_, shown(path), message);
}

void FieldReader::keys(const Json& j, const std::string& path, std::initializer_list<const char*> required,
                       std::initializer_list<const char*> optional) const {
  if (!j.is_object()) fail(path, "must be an object, got " + describe(j));
  std::vector<std::string> valid;
  for (const char* k : required) valid.emplace_back(k);
  for (const char* k : optional) valid.emplace_back(k);
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (std::find(valid.begin(), valid.end(), it.key()) != valid.end()) continue;
    std::string best;
    std::size_t bestDistance = 3;  // suggest only close matches
    std::string list;
    for (const std::string& v : valid) {
      list += (list.empty() ? "" : ", ") + v;
      const std::size_t dd = editDistance(it.key(), v);
      if (dd < bestDistance) {
        bestDistance = dd;
        best = v;
      }
    }
    fail(join(path, it.key()),
         "unknown key" + (best.empty() ? std::string() : " (did you mean '" + best + "'?)") + "; valid keys here: " + list);
  }
  for (const char* k : required)
    if (!j.contains(k)) fail(join(path, k), std::string("missing required key '") + k + "'");
}

double FieldReader::number(const Json& j, const std::string& path, const std::string& what) const {
  if (!j.is_number()) fail(path, "must be a number (" + what + "), got " + describe(j));
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(path, "must be a finite number (" + what + ")");
  return v;
}

double FieldReader::positive(const Json& j, const std::string& path, const std::string& what) const {
  const double v = number(j, path, what);
  if (!(v > 0.0)) fail(path, "must be > 0 (" + what + "), got " + num(v));
  return v;
}

double FieldReader::nonNegative(const Json& j, const std::string& path, const std::string& what) const {
  const double v = number(j, path, what);
  if (!(v >= 0.0)) fail(path, "must be >= 0 (" + what + "), got " + num(v));
  return v;
}

int FieldReader::integer(const Json& j, const std::string& path, const std::string& range) const {
  if (!j.is_number_integer() || j.get<std::int64_t>() < std::numeric_limits<int>::min() ||
      j.get<std::int64_t>() > std::numeric_limits<int>::max())
    fail(path, "must be an integer in " + range + ", got " + describeInteger(j));
  return static_cast<int>(j.get<std::int64_t>());
}

std::string FieldReader::string(const Json& j, const std::string& path, const std::string& what) const {
  if (!j.is_string()) fail(path, "must be a string (" + what + "), got " + describe(j));
  std::string s = j.get<std::string>();
  if (s.empty()) fail(path, "must be a non-empty string (" + what + ")");
  return s;
}

bool FieldReader::boolean(const Json& j, const std::string& path, const std::string& what) const {
  if (!j.is_boolean()) fail(path, "must be true or false (" + what + "), got " + describe(j));
  return j.get<bool>();
}

const Json& FieldReader::array(const Json& j, const std::string& path, const std::string& what, bool nonEmpty) const {
  if (!j.is_array()) fail(path, "must be an array (" + what + "), got " + describe(j));
  if (nonEmpty && j.empty()) fail(path, "must not be empty (" + what + ")");
  return j;
}

std::vector<double> FieldReader::tuple(const Json& j, const std::string& path, std::size_t n, const std::string& what,
                                       std::initializer_list<const char*> names) const {
  if (!j.is_array() || j.size() != n) fail(path, "must be an array of " + std::to_string(n) + " numbers " + what + ", got " +
                                                     (j.is_array() ? "an array of " + std::to_string(j.size()) : describe(j)));
  std::vector<double> out;
  auto name = names.begin();
  for (std::size_t k = 0; k < n; ++k, ++name) out.push_back(number(j[k], index(path, k), *name));
  return out;
}

}  // namespace formations::scenario::detail
