#pragma once
/// @file
/// How the scenario library's CSV files (telemetry.csv, events.csv) write numbers: the shortest
/// text that reads back as exactly the same value (std::to_chars round-trip form).
#include <charconv>
#include <cstdint>
#include <string>

namespace formations::scenario::detail {

/// Appends the shortest text that reads back as exactly `v`.
inline void appendNumber(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

/// Appends `v` in decimal.
inline void appendNumber(std::string& out, std::int64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

}  // namespace formations::scenario::detail
