// Scenario loading (parseScenario: JSON, validation and the check construction of the Team) and
// telemetry writing (TelemetryWriter: ground truth per follower plus CSV formatting).
#include "scenes.h"

#include <formations/scenario/scenario.h>
#include <formations/scenario/telemetry.h>

#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

namespace formations::bench {
namespace {

namespace fs = std::filesystem;
using benchmark::Counter;

std::string readText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void parseText(benchmark::State& state, const std::string& text, const std::string& name) {
  std::size_t followers = 0;
  for (auto _ : state) {
    const scenario::Scenario sc = scenario::parseScenario(text, name);
    followers = sc.team.followers.size();
    benchmark::DoNotOptimize(sc.dt);
  }
  state.SetItemsProcessed(state.iterations());  // scenarios per second
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(text.size()));
  state.counters["followers"] = static_cast<double>(followers);
}

// A shipped scenario, read once; the benchmark parses the text.
void BM_ScenarioParse(benchmark::State& state, const char* file) {
  const fs::path path = fs::path(FORMATIONS_ASSETS_DIR) / "scenarios" / file;
  const std::string text = readText(path);
  if (text.empty()) {
    state.SkipWithError(("cannot read " + path.string()).c_str());
    return;
  }
  parseText(state, text, path.string());
}
BENCHMARK_CAPTURE(BM_ScenarioParse, default, "default.json")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ScenarioParse, paper_fig4, "paper_fig4.json")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ScenarioParse, paper_fig5, "paper_fig5.json")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ScenarioParse, scripted_turns, "scripted_turns.json")->Unit(benchmark::kMicrosecond);

// A generated scenario with n followers in the benchmark grid: the cost of scenarios at scale.
void BM_ScenarioParseGenerated(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Formation f = grid("grid", n, Layout::kGrid);
  std::string text = R"({"name": "generated", "dt": 0.016666666666666666, "duration": 10,
    "vehicle_types": {"car": {"u_min": 2, "u_max": 20, "K_max": 0.2, "length": 4, "width": 2, "radius": 2.3}},
    "leader": {"type": "car", "pose": [0, 0, 0], "controller": {"kind": "script", "segments": [[10, 11, 0]]}},
    "formations": {"grid": [)";
  char buf[64];
  for (int i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof buf, "%s[%.17g, %.17g]", i ? ", " : "", f.slots[i].p, f.slots[i].q);
    text += buf;
  }
  text += "]},\n    \"followers\": [";
  for (int i = 0; i < n; ++i) text += i ? ", {\"type\": \"car\"}" : "{\"type\": \"car\"}";
  text += "],\n    \"schedule\": [{\"at\": 0, \"formation\": \"grid\"}]}\n";
  parseText(state, text, "generated.json");
}
BENCHMARK(BM_ScenarioParseGenerated)->Arg(100)->Arg(10000)->Unit(benchmark::kMillisecond);

// ------------------------------------------------------------------------------ telemetry

// A scratch file in memory where possible (/dev/shm), so that the disk does not set the pace.
fs::path scratchFile(const char* name) {
  std::error_code ec;
  const fs::path dir = fs::is_directory("/dev/shm", ec) ? fs::path("/dev/shm") : fs::temp_directory_path();
  return dir / (std::string("formations_bench_") + std::to_string(::getpid()) + "_" + name);
}

// One TelemetryWriter::write per iteration: the rows of the leader and n followers of a warmed
// team. The file is started afresh every ~64 MB (outside the timing).
void BM_TelemetryWrite(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Team& team = warmStaticTeam(n, Layout::kTiled);
  const fs::path path = scratchFile("telemetry.csv");
  constexpr std::int64_t kRowsPerFile = 300000;
  auto writer = std::make_unique<scenario::TelemetryWriter>(path);
  std::int64_t rows = 0, bytes = 0;
  for (auto _ : state) {
    writer->write(team);
    if (writer->rows() >= kRowsPerFile) {
      state.PauseTiming();
      writer->close();
      rows += writer->rows();
      bytes += static_cast<std::int64_t>(fs::file_size(path));
      writer = std::make_unique<scenario::TelemetryWriter>(path);
      state.ResumeTiming();
    }
  }
  writer->close();
  rows += writer->rows();
  bytes += static_cast<std::int64_t>(fs::file_size(path));
  fs::remove(path);
  state.SetItemsProcessed(rows);  // rows per second
  state.SetBytesProcessed(bytes);
  state.counters["per_row"] = Counter(static_cast<double>(rows), Counter::kIsRate | Counter::kInvert);
}
BENCHMARK(BM_TelemetryWrite)->Arg(5)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);

// scenario::groundTruth for every follower: the part of a telemetry row (and of
// SummaryBuilder::observe) that is not formatting.
void BM_TelemetryGroundTruth(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Team& team = warmStaticTeam(n, Layout::kTiled);
  for (auto _ : state)
    for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i) benchmark::DoNotOptimize(scenario::groundTruth(team, i));
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["per_row"] = Counter(n, Counter::kIsIterationInvariantRate | Counter::kInvert);
}
BENCHMARK(BM_TelemetryGroundTruth)->Arg(10000)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace formations::bench
