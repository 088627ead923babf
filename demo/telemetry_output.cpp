#include "telemetry_output.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <stdexcept>
#include <system_error>

namespace formations::demo {
namespace {

constexpr const char* kEveryFlag = "--telemetry-every";
constexpr const char* kVehiclesFlag = "--telemetry-vehicles";

// Digits only (no sign, no space) into `out`; false if empty, not all digits or too large.
bool parseDigits(const std::string& s, std::size_t begin, std::uint64_t& out) {
  if (begin >= s.size()) return false;
  const char* first = s.data() + begin;
  const char* last = s.data() + s.size();
  if (!std::all_of(first, last, [](char c) { return c >= '0' && c <= '9'; })) return false;
  const auto r = std::from_chars(first, last, out);
  return r.ec == std::errc() && r.ptr == last;
}

void applyEvery(TelemetrySettings& s, const std::string& v) {
  std::uint64_t n = 0;
  if (!parseDigits(v, 0, n) || n < 1 || n > static_cast<std::uint64_t>(kMaxTelemetryEvery)) {
    if (s.error.empty())
      s.error = std::string(kEveryFlag) + ": must be a whole number of steps from 1 to " +
                std::to_string(kMaxTelemetryEvery) + ", got '" + v + "'";
    return;
  }
  s.every = static_cast<std::int64_t>(n);
}

void applyVehicles(TelemetrySettings& s, const std::string& v) {
  auto fail = [&](const std::string& why) {
    if (s.error.empty())
      s.error = std::string(kVehiclesFlag) + ": " + why +
                " (valid: all, or a comma-separated list of the ids of telemetry.csv: leader, f0, f1, ...)";
  };
  VehicleSelection sel;
  if (v == "all") {
    s.vehicles = sel;
    return;
  }
  sel.all = false;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = v.find(',', start);
    const std::string item = v.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    std::uint64_t index = 0;
    if (item.empty()) return fail("empty entry in '" + v + "'");
    if (item == "all") return fail("'all' cannot be combined with other ids in '" + v + "'");
    if (item == "leader") {
      if (sel.leader) return fail("'leader' is listed twice");
      sel.leader = true;
    } else if (item[0] == 'f' && parseDigits(item, 1, index) && (item.size() == 2 || item[1] != '0')) {
      const auto f = static_cast<std::size_t>(index);
      if (std::find(sel.followers.begin(), sel.followers.end(), f) != sel.followers.end())
        return fail("'" + item + "' is listed twice");
      sel.followers.push_back(f);
    } else {
      return fail("'" + item + "' is not a vehicle id");
    }
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  std::sort(sel.followers.begin(), sel.followers.end());
  s.vehicles = std::move(sel);
}

}  // namespace

const std::vector<TelemetryFlag>& telemetryFlags() {
  static const std::vector<TelemetryFlag> table = {
      {kEveryFlag, "N", "telemetry rows of every Nth step only (step 0 and the last step always; default 1)", applyEvery},
      {kVehiclesFlag, "LIST",
       "telemetry rows of these vehicles only: all (default) or ids as in telemetry.csv, e.g. leader,f0,f3", applyVehicles},
  };
  return table;
}

std::optional<std::string> validate(const TelemetrySettings& settings) {
  if (!settings.error.empty()) return settings.error;
  return std::nullopt;
}

std::optional<std::string> checkSelection(const VehicleSelection& selection, std::size_t followers) {
  if (selection.all || selection.followers.empty() || selection.followers.back() < followers) return std::nullopt;
  const std::string have = followers == 0 ? "it has no followers" : "its followers are f0.." + ("f" + std::to_string(followers - 1));
  return std::string(kVehiclesFlag) + ": f" + std::to_string(selection.followers.back()) + " is not in this scenario: " + have;
}

std::string formationReport(const scenario::FormationTime& formation) {
  constexpr std::size_t kMaxIds = 10;
  char text[64];
  if (const std::optional<double> t = formation.formationTime()) {
    std::snprintf(text, sizeof text, "in formation at t = %.6g s", *t);
    return text;
  }
  std::string ids;
  std::size_t busy = 0;
  for (std::size_t i = 0; i < formation.followers(); ++i) {
    if (formation.acquiredAt(i)) continue;
    if (++busy <= kMaxIds) ids += (ids.empty() ? "f" : ", f") + std::to_string(i);
  }
  if (busy > kMaxIds) ids += " and " + std::to_string(busy - kMaxIds) + " more";
  return "not in formation at the end of the run: " + ids + " not static";
}

// ----------------------------------------------------------------------------- Telemetry

Telemetry::Telemetry(const std::filesystem::path& path, const TelemetrySettings& settings, std::int64_t /*lastStep*/)
    : writer_(path, settings.vehicles, settings.every) {}

}  // namespace formations::demo
