// formation_sweep: the acquisition sweep as a user command. For each seed of a scene family
// (size, start kind, vehicle type, leader path; demo/sweep_family.h) it runs the scene twice in
// the Bullet world formation_demo builds, with collision checking and without, and writes one
// CSV row: formation time checked and unchecked and their ratio (the price of safety), contacts,
// the smallest clearance and the most expensive step. `--shard K/N` runs every Nth seed, so
// that N machines share a sweep; `formation_sweep merge` joins their CSVs into the file one run
// would have written. `formation_sweep robust` runs the checked scenes of the baseline and of
// each variation of demo/sweep_robust.h (inflation ±10%, plan budget halved and doubled, another
// thread count) and writes, per variation, its successes and median formation time against the
// baseline's.
//
// Exit codes: 0 every checked run ended in formation without contacts (robust: every variation
// met the robustness goal), 1 runtime failure, 2 bad usage or an unusable input or output file,
// 3 a checked run had a vehicle contact, 5 a checked run did not end in formation, 6 (robust) a
// variation missed the goal, 128 + signal when interrupted (the rows of the finished scenes are
// kept).
#include "scenario_run.h"
#include "sweep_family.h"
#include "sweep_robust.h"
#include "sweep_run.h"

#include <formations/scenario/scenario.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace {

namespace fs = std::filesystem;
namespace fd = formations::demo;

constexpr const char* kProgram = "formation_sweep";
constexpr int kExitOk = 0, kExitRuntime = 1, kExitContact = 3, kExitNotFormed = 5, kExitNotRobust = 6;
constexpr const char* kHeader =
    "family,seed,followers,formation_time_checked_s,formation_time_unchecked_s,ratio,contact_steps,contact_pairs,"
    "contact_pairs_unchecked,min_clearance_m,worst_step_queries,worst_step_cpu_ms";
constexpr const char* kRunsHeader =
    "variation,family,seed,followers,plan_budget,collision_inflation,inflation_m,threads,parallel_min_followers,"
    "formation_time_s,contact_steps,contact_pairs,min_clearance_m,worst_step_queries,worst_step_cpu_ms";
constexpr const char* kSummaryHeader =
    "variation,plan_budget,collision_inflation,threads,parallel_min_followers,scenes,successes,baseline_successes,"
    "success_to_failure,median_formation_time_s,baseline_median_formation_time_s,median_change_pct,within_goal";

struct Options {
  fd::SweepFamily family;
  std::uint64_t firstSeed = 1, lastSeed = 10;
  int shard = 1, shards = 1;
  fd::SweepSettings settings;      // --threads, --parallel-min-followers, --plan-budget, --inflation-scale
  std::optional<fs::path> out;     // --out FILE; stdout when absent
  std::optional<fs::path> runs;    // --runs FILE (robust only)
  std::optional<fs::path> scenes;  // --write-scenes DIR
  std::string error;
  bool help = false;
};

using Flag = fd::CommandFlag<Options>;

// An output file that cannot be written (exit 2).
struct OutputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

void fail(Options& o, const std::string& message) {
  if (o.error.empty()) o.error = message;
}

// A whole number in [lo, hi] with no sign or other characters.
std::optional<std::uint64_t> whole(const std::string& v, std::uint64_t lo, std::uint64_t hi) {
  if (v.empty() || v.size() > 19 || v.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
  const std::uint64_t x = std::stoull(v);
  if (x < lo || x > hi) return std::nullopt;
  return x;
}

const std::vector<Flag>& flags() {
  static const std::vector<Flag> table = {
      {"--size", "N", "followers per scene, 1 to 1000 (default 10)",
       [](Options& o, const std::string& v) {
         if (const auto n = whole(v, 1, 1000)) o.family.followers = static_cast<int>(*n);
         else fail(o, "--size: must be a whole number from 1 to 1000, got '" + v + "'");
       }},
      {"--start", "KIND", "scattered (default) or packed",
       [](Options& o, const std::string& v) {
         if (const auto s = fd::parseSweepStart(v)) o.family.start = *s;
         else fail(o, "--start: must be scattered or packed, got '" + v + "'");
       }},
      {"--vehicle", "TYPE", "car (default: 4.5 x 1.8 m, 2-15 m/s) or aircraft (17 x 17 m, 30-120 m/s)",
       [](Options& o, const std::string& v) {
         if (const auto t = fd::parseSweepVehicle(v)) o.family.vehicle = *t;
         else fail(o, "--vehicle: must be car or aircraft, got '" + v + "'");
       }},
      {"--leader", "PATH", "straight (default) or turning (K = K_max / 10)",
       [](Options& o, const std::string& v) {
         if (const auto l = fd::parseSweepLeader(v)) o.family.leader = *l;
         else fail(o, "--leader: must be straight or turning, got '" + v + "'");
       }},
      {"--seeds", "A-B", "the seeds A to B, or one seed A (default 1-10)",
       [](Options& o, const std::string& v) {
         const std::size_t dash = v.find('-');
         const auto a = whole(v.substr(0, dash), 0, ~0ULL >> 1);
         const auto b = dash == std::string::npos ? a : whole(v.substr(dash + 1), 0, ~0ULL >> 1);
         if (a && b && *a <= *b) {
           o.firstSeed = *a;
           o.lastSeed = *b;
         } else {
           fail(o, "--seeds: must be A-B with whole numbers A <= B, or one seed A, got '" + v + "'");
         }
       }},
      {"--shard", "K/N", "run only the seeds of shard K of N (the K-th, (K+N)-th, ... seed of the range; default 1/1)",
       [](Options& o, const std::string& v) {
         const std::size_t slash = v.find('/');
         const auto k = slash == std::string::npos ? std::nullopt : whole(v.substr(0, slash), 1, 100000);
         const auto n = slash == std::string::npos ? std::nullopt : whole(v.substr(slash + 1), 1, 100000);
         if (k && n && *k <= *n) {
           o.shard = static_cast<int>(*k);
           o.shards = static_cast<int>(*n);
         } else {
           fail(o, "--shard: must be K/N with whole numbers 1 <= K <= N <= 100000, got '" + v + "'");
         }
       }},
      {"--duration", "S", "simulated time of each run, s, > 0 and at most 3600 (default 120)",
       [](Options& o, const std::string& v) {
         char* end = nullptr;
         const double s = std::strtod(v.c_str(), &end);
         if (*end == '\0' && std::isfinite(s) && s > 0 && s <= 3600) o.family.duration = s;
         else fail(o, "--duration: must be a time in (0, 3600] s, got '" + v + "'");
       }},
      {"--threads", "T", "threads that advance the followers, 0 to 256 (default 1; the rows are the same for every value)",
       [](Options& o, const std::string& v) {
         std::optional<int> t;
         if (const auto e = fd::parseThreads(v, t)) fail(o, *e);
         else o.settings.threads = *t;
       }},
      {"--parallel-min-followers", "N", "fewest followers for which a step uses the threads, 1 to 1000000000 (default 512)",
       [](Options& o, const std::string& v) {
         if (const auto n = whole(v, 1, 1000000000)) o.settings.parallelMinFollowers = static_cast<std::size_t>(*n);
         else fail(o, "--parallel-min-followers: must be a whole number from 1 to 1000000000, got '" + v + "'");
       }},
      {"--plan-budget", "N", "most acquisition curve searches started per step, 1 to 1000000 (default 6)",
       [](Options& o, const std::string& v) {
         if (const auto n = whole(v, 1, formations::kMaxPlanBudget)) o.settings.planBudget = static_cast<int>(*n);
         else fail(o, "--plan-budget: must be a whole number from 1 to " + std::to_string(formations::kMaxPlanBudget) + ", got '" + v + "'");
       }},
      {"--inflation-scale", "X", "multiplies the checker's inflation fraction 0.25, > 0 and at most 4 (default 1)",
       [](Options& o, const std::string& v) {
         char* end = nullptr;
         const double x = std::strtod(v.c_str(), &end);
         if (!v.empty() && *end == '\0' && std::isfinite(x) && x > 0 && x <= fd::kMaxInflationScale) o.settings.inflationScale = x;
         else fail(o, "--inflation-scale: must be a number in (0, 4] (the inflation fraction 0.25 times it is at most 1), got '" + v + "'");
       }},
      {"--out", "FILE", "write the CSV to FILE (written as FILE.partial, renamed when the sweep ends; default stdout)",
       [](Options& o, const std::string& v) { o.out = fs::path(v); }},
      {"--write-scenes", "DIR", "also write each scene as DIR/<family>-seed<N>.json (robust: -seed<N>-<variation>.json; run it again with formation_check)",
       [](Options& o, const std::string& v) { o.scenes = fs::path(v); }},
      {"--runs", "FILE", "robust only: also write one CSV row per checked run to FILE",
       [](Options& o, const std::string& v) { o.runs = fs::path(v); }},
      {"--help", nullptr, "print this help", [](Options& o, const std::string&) { o.help = true; }},
  };
  return table;
}

std::string usage() {
  return std::string("usage: formation_sweep [OPTIONS]\n"
                     "       formation_sweep robust [OPTIONS]\n"
                     "       formation_sweep merge OUT.csv IN.csv [IN.csv ...]\n\n"
                     "Runs each seed of a scene family twice, with and without collision checking, and writes one CSV\n"
                     "row per scene:\n  ") +
         kHeader +
         "\nEmpty fields: no formation time (some follower not static at the end) or no ratio. merge joins\n"
         "the CSVs of shards (same header, no scene twice) sorted by family and seed.\n\n"
         "robust runs the checked scenes of the baseline (the options' settings) and of each variation: inflation\n"
         "scale x0.9 and x1.1, plan budget halved and doubled, 2 threads (1 if the baseline has 2) on the pool\n"
         "(parallel_min_followers 1); it writes one summary row per variation to --out:\n  " +
         std::string(kSummaryHeader) +
         "\nand with --runs FILE one row per run:\n  " + kRunsHeader +
         "\nA success is a run in formation with no contact; the median counts a scene not in formation as\n"
         "infinitely slow; within_goal: no success turned into a failure and the median moved by at most 15%.\n\n"
         "Options:\n" +
         fd::flagHelp(flags(), 28) +
         "\nExit codes: 0 every checked run ended in formation without contacts, 1 runtime failure, 2 bad\n"
         "usage or file, 3 a checked run had a contact, 5 a checked run did not end in formation, 6 (robust)\n"
         "a variation missed the goal, 128 + signal when interrupted (the rows of finished scenes are kept).\n";
}

std::string field(double x) {
  if (!std::isfinite(x)) return "";
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", x);
  return b;
}
std::string field(const std::optional<double>& x) { return x ? field(*x) : ""; }

// One scenario of the sweep, checked or not, loaded the way a user's file is; `suffix` ends its name.
formations::scenario::Scenario scene(const Options& o, const fd::SweepSettings& settings, std::uint64_t seed, bool checked,
                                     std::string& json, const std::string& suffix = "") {
  json = fd::sweepScenarioJson(o.family, seed, checked, settings);
  return formations::scenario::parseScenario(json, fd::familyName(o.family) + "-seed" + std::to_string(seed) + suffix + ".json");
}

// --write-scenes DIR made, or the message of a usage error.
std::optional<std::string> makeScenesFolder(const Options& o) {
  if (!o.scenes) return std::nullopt;
  std::error_code ec;
  fs::create_directories(*o.scenes, ec);
  if (ec || !fs::is_directory(*o.scenes)) return "--write-scenes: cannot create the folder '" + o.scenes->string() + "'";
  return std::nullopt;
}

// The CSV sink: stdout, or FILE.partial renamed to FILE by close().
class CsvOut {
 public:
  // `flag` names the option that gave the path, for the message when it cannot be written.
  explicit CsvOut(const std::optional<fs::path>& path, const char* flag = "--out") : path_(path) {
    if (!path_) return;
    partial_ = fs::path(path_->string() + ".partial");
    file_ = std::fopen(partial_.c_str(), "w");
    if (!file_) throw OutputError("cannot write '" + partial_.string() + "' (" + flag + ")");
  }
  ~CsvOut() {
    if (file_ && file_ != stdout) std::fclose(file_);
  }
  void line(const std::string& s) {
    std::FILE* f = file_ ? file_ : stdout;
    std::fputs((s + "\n").c_str(), f);
    std::fflush(f);  // a row is kept as soon as its scene ends
  }
  void close() {
    if (!path_) return;
    const bool ok = std::fclose(file_) == 0;
    file_ = nullptr;
    if (!ok) throw std::runtime_error("cannot write '" + partial_.string() + "'");
    fs::rename(partial_, *path_);
  }

 private:
  std::optional<fs::path> path_;
  fs::path partial_;
  std::FILE* file_ = nullptr;
};

int sweep(const Options& o) {
  if (const auto e = makeScenesFolder(o)) return fd::usageError(kProgram, *e);
  std::optional<CsvOut> csv;
  try {
    csv.emplace(o.out);
  } catch (const OutputError& e) {
    return fd::usageError(kProgram, e.what());
  }
  csv->line(kHeader);
  const std::string family = fd::familyName(o.family);
  int scenes = 0, formed = 0, touched = 0;
  std::vector<double> ratios;
  for (std::uint64_t seed = o.firstSeed;; ++seed) {
    if (fd::receivedSignal()) break;
    if (static_cast<int>((seed - o.firstSeed) % static_cast<std::uint64_t>(o.shards)) == o.shard - 1) {
      std::string json;
      const auto checkedScene = scene(o, o.settings, seed, true, json);
      if (o.scenes) std::ofstream(*o.scenes / (family + "-seed" + std::to_string(seed) + ".json")) << json;
      const fd::SweepOutcome checked = fd::runSweepScene(checkedScene, kProgram);
      const fd::SweepOutcome unchecked = checked.interrupted ? checked : fd::runSweepScene(scene(o, o.settings, seed, false, json), kProgram);
      if (checked.interrupted || unchecked.interrupted) break;
      std::optional<double> ratio;
      if (checked.formationTime && unchecked.formationTime && *unchecked.formationTime > 0)
        ratio = *checked.formationTime / *unchecked.formationTime;
      csv->line(family + "," + std::to_string(seed) + "," + std::to_string(o.family.followers) + "," + field(checked.formationTime) +
                "," + field(unchecked.formationTime) + "," + field(ratio) + "," + std::to_string(checked.contactSteps) + "," +
                std::to_string(checked.contactPairs) + "," + std::to_string(unchecked.contactPairs) + "," +
                field(checked.minClearance) + "," + std::to_string(checked.worstStepQueries) + "," + field(checked.worstStepCpuMs));
      std::fprintf(stderr, "%s: %s seed %llu: formation time %s s checked, %s s unchecked; contact pairs %lld; clearance %s m\n",
                   kProgram, family.c_str(), static_cast<unsigned long long>(seed),
                   checked.formationTime ? field(checked.formationTime).c_str() : "none",
                   unchecked.formationTime ? field(unchecked.formationTime).c_str() : "none",
                   static_cast<long long>(checked.contactPairs), field(checked.minClearance).c_str());
      ++scenes;
      formed += checked.formationTime ? 1 : 0;
      touched += checked.contactPairs > 0 ? 1 : 0;
      if (ratio) ratios.push_back(*ratio);
    }
    if (seed == o.lastSeed) break;
  }
  csv->close();
  std::sort(ratios.begin(), ratios.end());
  std::fprintf(stderr, "%s: %s: %d scenes; in formation %d; with contacts %d; ratio median %s, worst %s\n", kProgram, family.c_str(),
               scenes, formed, touched, ratios.empty() ? "-" : field(ratios[ratios.size() / 2]).c_str(),
               ratios.empty() ? "-" : field(ratios.back()).c_str());
  if (const int sig = fd::receivedSignal()) {
    std::fprintf(stderr, "%s: interrupted by %s: the rows of %d finished scenes are kept\n", kProgram, fd::signalName(sig), scenes);
    return 128 + sig;
  }
  if (touched > 0) return kExitContact;
  return formed == scenes ? kExitOk : kExitNotFormed;
}

// formation_sweep robust: every seed's checked scene with the baseline's settings and each
// variation's, then one summary row per variation.
int robust(const Options& o) {
  if (o.shards != 1) return fd::usageError(kProgram, "--shard: robust compares whole seed ranges; run it without --shard");
  if (const auto e = makeScenesFolder(o)) return fd::usageError(kProgram, *e);
  std::optional<CsvOut> summary, runs;
  try {
    summary.emplace(o.out);
    if (o.runs) runs.emplace(o.runs, "--runs");
  } catch (const OutputError& e) {
    return fd::usageError(kProgram, e.what());
  }
  if (runs) runs->line(kRunsHeader);
  const std::string family = fd::familyName(o.family);
  const std::vector<fd::RobustVariation> variations = fd::robustVariations(o.settings);
  std::vector<std::vector<fd::RobustRun>> results(variations.size());
  auto inflation = [](const fd::SweepSettings& s) { return field(s.inflationScale * formations::kDefaultInflationFraction); };
  bool interrupted = false;
  int runsDone = 0;
  for (std::uint64_t seed = o.firstSeed; !interrupted; ++seed) {
    for (std::size_t v = 0; v < variations.size() && !interrupted; ++v) {
      const fd::SweepSettings& s = variations[v].settings;
      const std::string suffix = "-" + variations[v].name;
      std::string json;
      const auto sc = scene(o, s, seed, true, json, suffix);
      if (o.scenes) std::ofstream(*o.scenes / (family + "-seed" + std::to_string(seed) + suffix + ".json")) << json;
      const fd::SweepOutcome r = fd::runSweepScene(sc, kProgram);
      interrupted = r.interrupted;
      if (interrupted) break;
      if (runs)
        runs->line(variations[v].name + "," + family + "," + std::to_string(seed) + "," + std::to_string(o.family.followers) + "," +
                   std::to_string(s.planBudget) + "," + inflation(s) + "," + field(r.inflation) + "," + std::to_string(s.threads) + "," +
                   std::to_string(s.parallelMinFollowers) + "," + field(r.formationTime) + "," + std::to_string(r.contactSteps) +
                   "," + std::to_string(r.contactPairs) + "," + field(r.minClearance) + "," + std::to_string(r.worstStepQueries) +
                   "," + field(r.worstStepCpuMs));
      std::fprintf(stderr, "%s: %s seed %llu %s: formation time %s s; contact pairs %lld\n", kProgram, family.c_str(),
                   static_cast<unsigned long long>(seed), variations[v].name.c_str(),
                   r.formationTime ? field(r.formationTime).c_str() : "none", static_cast<long long>(r.contactPairs));
      results[v].push_back({r.formationTime, r.contactPairs});
      ++runsDone;
    }
    if (seed == o.lastSeed || fd::receivedSignal()) break;
  }
  if (runs) runs->close();
  if (interrupted || fd::receivedSignal()) {
    const int sig = fd::receivedSignal();
    std::fprintf(stderr, "%s: interrupted by %s: the rows of %d finished runs are kept; no summary\n", kProgram,
                 fd::signalName(sig), runsDone);
    return 128 + sig;
  }
  summary->line(kSummaryHeader);
  std::fprintf(stderr, "%s: %s, seeds %llu-%llu: robustness against the baseline (goal: no success lost, median within %g%%)\n",
               kProgram, family.c_str(), static_cast<unsigned long long>(o.firstSeed), static_cast<unsigned long long>(o.lastSeed),
               fd::kRobustMedianChangePercent);
  std::fprintf(stderr, "| variation | plan budget | inflation | threads | successes | success to failure | median s | change %% | goal |\n"
                       "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
  bool robustAll = true;
  for (std::size_t v = 0; v < variations.size(); ++v) {
    const fd::SweepSettings& s = variations[v].settings;
    const fd::RobustSummary r = fd::summarizeRobust(results[0], results[v]);
    robustAll = robustAll && r.withinGoal;
    summary->line(variations[v].name + "," + std::to_string(s.planBudget) + "," + inflation(s) + "," + std::to_string(s.threads) + "," +
                  std::to_string(s.parallelMinFollowers) + "," + std::to_string(r.scenes) + "," + std::to_string(r.successes) + "," +
                  std::to_string(r.baselineSuccesses) + "," + std::to_string(r.successToFailure) + "," + field(r.median) + "," +
                  field(r.baselineMedian) + "," + field(r.changePercent) + "," + (r.withinGoal ? "yes" : "no"));
    char change[32] = "-";
    if (r.changePercent) std::snprintf(change, sizeof change, "%+.1f", *r.changePercent);
    std::fprintf(stderr, "| %s | %d | %s | %d | %d/%d | %d | %s | %s | %s |\n", variations[v].name.c_str(), s.planBudget,
                 inflation(s).c_str(), s.threads, r.successes, r.scenes, r.successToFailure,
                 r.median ? field(r.median).c_str() : "none", change, r.withinGoal ? "yes" : "no");
  }
  summary->close();
  return robustAll ? kExitOk : kExitNotRobust;
}

// formation_sweep merge OUT IN...: the rows of every IN (same header, no family and seed twice),
// sorted by family and seed.
int merge(int argc, char** argv) {
  if (argc < 4) return fd::usageError(kProgram, "merge needs OUT.csv and at least one IN.csv");
  std::map<std::pair<std::string, std::uint64_t>, std::pair<std::string, std::string>> rows;  // key -> (row, where)
  for (int k = 3; k < argc; ++k) {
    std::ifstream in(argv[k]);
    if (!in) return fd::usageError(kProgram, std::string(argv[k]) + ": cannot read it");
    std::string line;
    if (!std::getline(in, line) || line != kHeader)
      return fd::usageError(kProgram, std::string(argv[k]) + ": line 1: not a formation_sweep CSV (expected the header '" + kHeader + "')");
    for (int n = 2; std::getline(in, line); ++n) {
      const std::string where = std::string(argv[k]) + ": line " + std::to_string(n);
      const std::size_t a = line.find(','), b = a == std::string::npos ? a : line.find(',', a + 1);
      const auto seed = b == std::string::npos ? std::nullopt : whole(line.substr(a + 1, b - a - 1), 0, ~0ULL >> 1);
      if (!seed || std::count(line.begin(), line.end(), ',') != std::count(kHeader, kHeader + std::string(kHeader).size(), ','))
        return fd::usageError(kProgram, where + ": not a row of the header's fields (family,seed,...)");
      const auto [it, fresh] = rows.try_emplace({line.substr(0, a), *seed}, line, where);
      if (!fresh) return fd::usageError(kProgram, where + ": scene " + line.substr(0, b) + " is also in " + it->second.second);
    }
  }
  try {
    CsvOut out{fs::path(argv[2])};
    out.line(kHeader);
    for (const auto& [key, row] : rows) out.line(row.first);
    out.close();
  } catch (const OutputError& e) {
    return fd::usageError(kProgram, e.what());
  }
  std::fprintf(stderr, "%s: merged %zu rows from %d files into %s\n", kProgram, rows.size(), argc - 3, argv[2]);
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  fd::installSignalHandlers();
  try {
    if (argc >= 2 && std::string(argv[1]) == "merge") return merge(argc, argv);
    const bool robustMode = argc >= 2 && std::string(argv[1]) == "robust";
    Options o;
    std::optional<fs::path> positional;
    // robust: its options follow the command word, read as if it were the program name.
    if (const auto error = fd::parseCommandLine(argc - (robustMode ? 1 : 0), argv + (robustMode ? 1 : 0), flags(), o, positional))
      return fd::usageError(kProgram, *error);
    if (positional)
      return fd::usageError(kProgram, "unexpected argument '" + positional->string() + "' (the commands are robust and merge, first)");
    if (!o.error.empty()) return fd::usageError(kProgram, o.error);
    if (o.help) {
      std::fputs(usage().c_str(), stdout);
      return kExitOk;
    }
    if (o.runs && !robustMode) return fd::usageError(kProgram, "--runs: only with formation_sweep robust (the sweep's rows go to --out)");
    return robustMode ? robust(o) : sweep(o);
  } catch (const formations::scenario::ScenarioError& e) {
    std::fprintf(stderr, "%s: %s\n", kProgram, e.what());
    return kExitRuntime;  // a generated scene the loader refuses is the sweep's own defect
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kProgram, e.what());
    return kExitRuntime;
  }
}
