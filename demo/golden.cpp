#include "golden.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>
#include <unordered_map>

namespace formations::demo {
namespace {

constexpr const char* kMagic = "formations-golden";
constexpr int kFormat = 1;

std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

bool parseHex(std::string_view s, std::uint64_t& out) {
  if (s.size() != 16) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out, 16);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() &&
         std::all_of(s.begin(), s.end(), [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); });
}

bool parseCount(std::string_view s, std::int64_t& out) {
  if (s.empty() || !std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; })) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

std::vector<std::string_view> words(std::string_view line) {
  std::vector<std::string_view> w;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && line[i] == ' ') ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ') ++i;
    if (i > start) w.push_back(line.substr(start, i - start));
  }
  return w;
}

}  // namespace

std::string hex64(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::int64_t goldenBlockSteps(std::int64_t steps) noexcept {
  return std::max<std::int64_t>(1, (steps + 1 + kGoldenBlocks - 1) / kGoldenBlocks);
}

TelemetryDigest digestTelemetry(const std::filesystem::path& file, const std::string& scenario, std::int64_t steps) {
  TelemetryDigest d;
  d.scenario = scenario;
  d.steps = steps;
  d.blockSteps = goldenBlockSteps(steps);
  const std::size_t blocks = static_cast<std::size_t>(steps / d.blockSteps + 1);
  d.blockStart.assign(blocks, 0.0);
  d.blockEnd.assign(blocks, 0.0);
  std::vector<char> blockSeen(blocks, 0);

  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + file.string() + ": " + std::strerror(errno));
  std::unordered_map<std::string, std::size_t> index;
  std::string line;
  std::int64_t lineNo = 0;
  while (std::getline(in, line)) {
    ++lineNo;
    const bool newline = !in.eof();  // the last line may lack its '\n'
    d.file = fnv1a64(line, d.file);
    if (newline) d.file = fnv1a64("\n", d.file);
    if (lineNo == 1) continue;  // the header
    // step,t,id,...
    const std::size_t c1 = line.find(','), c2 = c1 == std::string::npos ? c1 : line.find(',', c1 + 1),
                      c3 = c2 == std::string::npos ? c2 : line.find(',', c2 + 1);
    std::int64_t step = 0;
    double t = 0.0;
    const auto rs = std::from_chars(line.data(), line.data() + std::min(c1, line.size()), step);
    const auto rt = c2 == std::string::npos ? std::from_chars_result{nullptr, std::errc::invalid_argument}
                                            : std::from_chars(line.data() + c1 + 1, line.data() + c2, t);
    if (c3 == std::string::npos || rs.ec != std::errc() || rt.ec != std::errc() || step < 0 || step > steps)
      throw std::runtime_error(file.string() + ":" + std::to_string(lineNo) + ": not a telemetry row of steps 0.." +
                               std::to_string(steps) + ": " + line.substr(0, 80));
    const std::string id = line.substr(c2 + 1, c3 - c2 - 1);
    auto [it, fresh] = index.try_emplace(id, d.vehicles.size());
    if (fresh) d.vehicles.push_back({id, std::vector<std::uint64_t>(blocks, kFnv64Basis)});
    const std::size_t b = static_cast<std::size_t>(step / d.blockSteps);
    std::uint64_t& h = d.vehicles[it->second].blocks[b];
    h = fnv1a64(line, h);
    h = fnv1a64("\n", h);
    if (!blockSeen[b]) d.blockStart[b] = t;
    blockSeen[b] = 1;
    d.blockEnd[b] = t;
    ++d.rows;
  }
  if (in.bad()) throw std::runtime_error("cannot read " + file.string() + ": " + std::strerror(errno));
  return d;
}

void writeGolden(const std::filesystem::path& file, const TelemetryDigest& d, const std::string& regenerate) {
  std::ostringstream s;
  s << "# formation_check golden file: FNV-1a 64-bit hashes of telemetry.csv of scenario '" << d.scenario << "',\n"
    << "# the whole file and each vehicle's rows in blocks of " << d.blockSteps << " steps. After a change that\n"
    << "# is meant to alter the telemetry (the build, compiler and Bullet version count too), regenerate it with\n"
    << "#   " << regenerate << "\n"
    << "# or, for a case of formations_add_scenario_test, cmake --build BUILD --target formations_write_goldens\n"
    << kMagic << ' ' << kFormat << '\n'
    << "scenario " << d.scenario << '\n'
    << "steps " << d.steps << '\n'
    << "rows " << d.rows << '\n'
    << "block_steps " << d.blockSteps << '\n'
    << "telemetry " << hex64(d.file) << '\n';
  for (const TelemetryDigest::Vehicle& v : d.vehicles) {
    s << "vehicle " << v.id;
    for (std::uint64_t h : v.blocks) s << ' ' << hex64(h);
    s << '\n';
  }
  std::filesystem::path tmp = file;
  tmp += ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write " + tmp.string() + ": " + std::strerror(errno));
    out << s.str();
    out.close();
    if (!out) throw std::runtime_error("cannot write " + tmp.string() + ": " + std::strerror(errno));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp.string() + " to " + file.string() + ": " + ec.message());
}

TelemetryDigest readGolden(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw GoldenError(file.string() + ": cannot read the golden file: " + std::strerror(errno));
  TelemetryDigest d;
  std::string line;
  int lineNo = 0;
  bool magic = false, haveSteps = false, haveRows = false, haveBlock = false, haveFile = false, haveName = false;
  auto fail = [&](const std::string& what) -> GoldenError {
    return GoldenError(file.string() + ":" + std::to_string(lineNo) + ": " + what +
                       " (a golden file is written by formation_check SCENARIO --write-golden FILE)");
  };
  while (std::getline(in, line)) {
    ++lineNo;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string_view> w = words(line);
    if (!magic) {
      if (w.size() != 2 || w[0] != kMagic || w[1] != std::to_string(kFormat))
        throw fail(std::string("expected the first line '") + kMagic + " " + std::to_string(kFormat) + "'");
      magic = true;
      continue;
    }
    const std::string_view key = w[0];
    auto count = [&](std::int64_t& out, bool& have) {
      if (have) throw fail("'" + std::string(key) + "' given twice");
      if (w.size() != 2 || !parseCount(w[1], out)) throw fail("'" + std::string(key) + "' needs one whole number");
      have = true;
    };
    if (key == "scenario") {
      if (haveName || w.size() < 2) throw fail("'scenario' needs a name, once");
      d.scenario = line.substr(line.find("scenario") + 9);
      haveName = true;
    } else if (key == "steps") {
      count(d.steps, haveSteps);
    } else if (key == "rows") {
      count(d.rows, haveRows);
    } else if (key == "block_steps") {
      count(d.blockSteps, haveBlock);
      if (d.blockSteps < 1) throw fail("'block_steps' must be at least 1");
    } else if (key == "telemetry") {
      if (haveFile || w.size() != 2 || !parseHex(w[1], d.file)) throw fail("'telemetry' needs one hash of 16 lower-case hex digits, once");
      haveFile = true;
    } else if (key == "vehicle") {
      if (!haveSteps || !haveBlock) throw fail("'vehicle' lines come after 'steps' and 'block_steps'");
      const std::size_t blocks = static_cast<std::size_t>(d.steps / d.blockSteps + 1);
      if (w.size() != 2 + blocks)
        throw fail("'vehicle' needs an id and " + std::to_string(blocks) + " hashes (one per block of " +
                   std::to_string(d.blockSteps) + " steps), got " + std::to_string(w.size() < 2 ? 0 : w.size() - 2));
      TelemetryDigest::Vehicle v;
      v.id = std::string(w[1]);
      for (std::size_t k = 2; k < w.size(); ++k) {
        std::uint64_t h = 0;
        if (!parseHex(w[k], h)) throw fail("'" + std::string(w[k]) + "' is not a hash of 16 lower-case hex digits");
        v.blocks.push_back(h);
      }
      for (const auto& other : d.vehicles)
        if (other.id == v.id) throw fail("vehicle '" + v.id + "' listed twice");
      d.vehicles.push_back(std::move(v));
    } else {
      throw fail("unknown record '" + std::string(key) +
                 "' (valid: scenario, steps, rows, block_steps, telemetry, vehicle)");
    }
  }
  if (!magic) throw GoldenError(file.string() + ": empty golden file (a golden file is written by formation_check SCENARIO --write-golden FILE)");
  if (!haveName || !haveSteps || !haveRows || !haveBlock || !haveFile)
    throw GoldenError(file.string() + ": incomplete golden file: it needs scenario, steps, rows, block_steps and telemetry records");
  return d;
}

std::vector<Failure> compareGolden(const TelemetryDigest& golden, const TelemetryDigest& actual,
                                   const std::filesystem::path& goldenFile) {
  std::vector<Failure> out;
  if (golden.file == actual.file) return out;
  auto add = [&](std::string vehicle, double t, std::string text) {
    out.push_back({CheckKind::kGolden, std::move(vehicle), t, std::move(text)});
  };
  const double end = actual.blockEnd.empty() ? 0.0 : actual.blockEnd.back();
  if (golden.scenario != actual.scenario || golden.steps != actual.steps || golden.blockSteps != actual.blockSteps) {
    add("telemetry", 0.0, "this run is scenario '" + actual.scenario + "' of " + std::to_string(actual.steps) +
                              " steps, the golden " + goldenFile.string() + " is of '" + golden.scenario + "' of " +
                              std::to_string(golden.steps) + " steps (telemetry hash " + hex64(actual.file) +
                              ", golden " + hex64(golden.file) + ")");
    return out;
  }
  for (const TelemetryDigest::Vehicle& v : actual.vehicles) {
    const auto g = std::find_if(golden.vehicles.begin(), golden.vehicles.end(), [&](const auto& x) { return x.id == v.id; });
    if (g == golden.vehicles.end()) {
      add(v.id, 0.0, "has telemetry rows, the golden " + goldenFile.string() + " has none");
      continue;
    }
    for (std::size_t b = 0; b < v.blocks.size() && b < g->blocks.size(); ++b) {
      if (v.blocks[b] == g->blocks[b]) continue;
      const std::int64_t s0 = static_cast<std::int64_t>(b) * actual.blockSteps;
      const std::int64_t s1 = std::min(actual.steps, s0 + actual.blockSteps - 1);
      const double t0 = b < actual.blockStart.size() ? actual.blockStart[b] : 0.0;
      const double t1 = b < actual.blockEnd.size() ? actual.blockEnd[b] : 0.0;
      std::size_t later = 0;
      for (std::size_t k = b + 1; k < v.blocks.size() && k < g->blocks.size(); ++k) later += v.blocks[k] != g->blocks[k];
      add(v.id, t0, "telemetry rows first differ in steps " + std::to_string(s0) + "-" + std::to_string(s1) + " (t = " +
                        number(t0) + "-" + number(t1) + " s" + (later ? ", and in " + std::to_string(later) + " later blocks" : "") +
                        ") from the golden " + goldenFile.string());
      break;
    }
  }
  for (const TelemetryDigest::Vehicle& g : golden.vehicles) {
    const bool here = std::any_of(actual.vehicles.begin(), actual.vehicles.end(), [&](const auto& x) { return x.id == g.id; });
    if (!here) add(g.id, end, "has no telemetry rows, the golden " + goldenFile.string() + " has");
  }
  if (out.empty())
    add("telemetry", 0.0, "telemetry.csv hash " + hex64(actual.file) + " differs from the golden's " + hex64(golden.file) +
                              " though every vehicle's rows agree (the header or the row order changed)");
  return out;
}

}  // namespace formations::demo
