#pragma once
/// @file The fields of one CSV line, split at every comma (the project's CSVs quote nothing).
#include <string>
#include <vector>

namespace formations::testing {

inline std::vector<std::string> csvFields(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t c = line.find(',', start);
    out.push_back(line.substr(start, c == std::string::npos ? std::string::npos : c - start));
    if (c == std::string::npos) return out;
    start = c + 1;
  }
}

}  // namespace formations::testing
