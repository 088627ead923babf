// formation_sweep (demo/formation_sweep.cpp) through the real binary: shards merged give the
// rows of one run; a row agrees with its scene run on its own by formation_check, read from that
// run's telemetry with this file's own geometry; bad arguments and files exit 2 naming them.
#include "check_process.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using formations::testing::Row;
using formations::testing::TempDir;
using Json = nlohmann::json;

const std::string kSweep = FORMATIONS_SWEEP_EXE;

std::vector<std::string> linesOf(const fs::path& file) {
  std::vector<std::string> lines;
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// The row without its last field, worst_step_cpu_ms: measured CPU time, which no two runs share.
std::string withoutCpu(const std::string& row) { return row.substr(0, row.rfind(',')); }

// The exit code the rows call for: 3 if a checked run touched, else 5 if one did not form, else 0.
int expectedExit(const std::vector<std::string>& lines) {
  bool touched = false, unformed = false;
  for (std::size_t k = 1; k < lines.size(); ++k) {
    const std::vector<std::string> f = formations::testing::csvFields(lines[k]);
    touched = touched || f[7] != "0";
    unformed = unformed || f[3].empty();
  }
  return touched ? 3 : unformed ? 5 : 0;
}

TEST(Sweep, ShardsMergedEqualOneRun) {
  TempDir dir;
  const std::vector<std::string> family = {"--size", "4", "--start", "packed", "--seeds", "1-5", "--duration", "15"};
  auto run = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = family;
    args.insert(args.end(), extra.begin(), extra.end());
    return formations::testing::runProgram(kSweep, args, dir.path());
  };
  const auto whole = run({"--out", "all.csv"});
  const std::vector<std::string> all = linesOf(dir.path() / "all.csv");
  ASSERT_EQ(all.size(), 6u) << whole.err;
  EXPECT_EQ(whole.exitCode, expectedExit(all)) << whole.err;
  for (int k = 1; k <= 3; ++k) {
    const auto shard = run({"--shard", std::to_string(k) + "/3", "--out", "s" + std::to_string(k) + ".csv"});
    EXPECT_EQ(shard.exitCode, expectedExit(linesOf(dir.path() / ("s" + std::to_string(k) + ".csv")))) << shard.err;
  }
  // Shard k of 3 holds the k-th, (k+3)-th, ... seed of the range.
  const std::vector<std::string> first = linesOf(dir.path() / "s1.csv");
  ASSERT_EQ(first.size(), 3u);
  EXPECT_EQ(formations::testing::csvFields(first[1])[1], "1");
  EXPECT_EQ(formations::testing::csvFields(first[2])[1], "4");
  EXPECT_EQ(linesOf(dir.path() / "s3.csv").size(), 2u);

  const auto merged = formations::testing::runProgram(kSweep, {"merge", "merged.csv", "s3.csv", "s1.csv", "s2.csv"}, dir.path());
  ASSERT_EQ(merged.exitCode, 0) << merged.err;
  const std::vector<std::string> joined = linesOf(dir.path() / "merged.csv");
  ASSERT_EQ(joined.size(), all.size());
  EXPECT_EQ(joined[0], all[0]);
  for (std::size_t k = 1; k < all.size(); ++k) EXPECT_EQ(withoutCpu(joined[k]), withoutCpu(all[k])) << "row " << k;
  EXPECT_FALSE(fs::exists(dir.path() / "all.csv.partial"));
}

// Distance from point (x, y) to the length × width rectangle at `pose`: in the rectangle's own
// frame, how far the point lies outside each half extent.
double pointToBox(double x, double y, const Row& pose, double length, double width) {
  const double c = std::cos(pose.theta), s = std::sin(pose.theta), dx = x - pose.x, dy = y - pose.y;
  const double lx = c * dx + s * dy, ly = -s * dx + c * dy;
  return std::hypot(std::max(std::abs(lx) - length / 2, 0.0), std::max(std::abs(ly) - width / 2, 0.0));
}

// The smallest distance from `samples` points spread evenly along a's boundary to box b: at
// least the boxes' distance, and at most half a sample spacing above it (distance to b is
// 1-Lipschitz along a's boundary, and a's closest point is within half a spacing of a sample).
double sampledDistance(const Row& a, const Row& b, double length, double width, int samples) {
  const double perimeter = 2 * (length + width), c = std::cos(a.theta), s = std::sin(a.theta);
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < samples; ++k) {
    double u = perimeter * k / samples, lx = 0, ly = 0;
    if (u < length) { lx = -length / 2 + u; ly = -width / 2; }
    else if ((u -= length) < width) { lx = length / 2; ly = -width / 2 + u; }
    else if ((u -= width) < length) { lx = length / 2 - u; ly = width / 2; }
    else { u -= length; lx = -length / 2; ly = width / 2 - u; }
    best = std::min(best, pointToBox(a.x + c * lx - s * ly, a.y + s * lx + c * ly, b, length, width));
  }
  return best;
}

TEST(Sweep, RowAgreesWithItsSceneRunAlone) {
  TempDir dir;
  const auto sweep = formations::testing::runProgram(
      kSweep, {"--size", "5", "--start", "packed", "--seeds", "2", "--duration", "20", "--out", "row.csv", "--write-scenes", "scenes"},
      dir.path());
  const std::vector<std::string> lines = linesOf(dir.path() / "row.csv");
  ASSERT_EQ(lines.size(), 2u) << sweep.err;
  const std::vector<std::string> row = formations::testing::csvFields(lines[1]);
  ASSERT_EQ(row.size(), formations::testing::csvFields(lines[0]).size());
  EXPECT_EQ(row[0], "car-packed-straight-5");
  EXPECT_EQ(row[1], "2");
  const fs::path scene = dir.path() / "scenes" / "car-packed-straight-5-seed2.json";
  ASSERT_TRUE(fs::exists(scene));

  const auto check = formations::testing::runProgram(FORMATIONS_CHECK_EXE, {scene.string(), "--out", "alone"}, dir.path());
  ASSERT_TRUE(check.exitCode == 0 || check.exitCode == 3) << check.err;
  const std::vector<Row> rows = formations::testing::readTelemetry(dir.path() / "alone" / "telemetry.csv");
  const Json summary = Json::parse(std::ifstream(dir.path() / "alone" / "summary.json"));

  // Formation time: the latest follower's last step out of static mode, from the telemetry.
  std::optional<double> formed = 0.0;
  for (const auto& [id, own] : formations::testing::followerRows(rows)) {
    const std::optional<double> t = formations::testing::lastNotStatic(own);
    formed = formed && t ? std::optional<double>(std::max(*formed, *t)) : std::nullopt;
  }
  if (formed) EXPECT_NEAR(std::stod(row[3]), *formed, 1e-6);
  else EXPECT_TRUE(row[3].empty()) << row[3];
  EXPECT_EQ(std::stoll(row[7]), summary["vehicle_contacts"]["pairs"].get<long long>());

  // Clearance: every pair of cars (4.5 × 1.8 m, the leader's body included) at every step,
  // sampled along both boundaries.
  const double length = 4.5, width = 1.8;
  const int samples = 800;
  const double spacing = 2 * (length + width) / samples;
  std::map<long long, std::vector<Row>> byStep;
  for (const Row& r : rows) byStep[r.step].push_back(r);
  ASSERT_EQ(byStep.size(), 20u * 60u + 1u);
  double sampled = std::numeric_limits<double>::infinity();
  for (const auto& [step, vehicles] : byStep) {
    ASSERT_EQ(vehicles.size(), 6u);
    for (std::size_t i = 0; i < vehicles.size(); ++i)
      for (std::size_t j = i + 1; j < vehicles.size(); ++j) {
        if (std::hypot(vehicles[i].x - vehicles[j].x, vehicles[i].y - vehicles[j].y) > sampled + 2 * length) continue;
        sampled = std::min({sampled, sampledDistance(vehicles[i], vehicles[j], length, width, samples),
                            sampledDistance(vehicles[j], vehicles[i], length, width, samples)});
      }
  }
  const double clearance = std::stod(row[9]);
  EXPECT_LE(clearance, sampled + 1e-9);
  EXPECT_GE(clearance, sampled - spacing / 2 - 1e-9);
  EXPECT_GT(clearance, 0.0);  // a packed start of cars, checked: no contact
  EXPECT_GE(std::stoi(row[10]), 1);  // acquiring followers asked the checker something
}

TEST(Sweep, BadArgumentsAndFilesExitTwoNamingThem) {
  TempDir dir;
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  formations::testing::writeFile(dir.path() / "other.csv", "step,t\n1,2\n");
  formations::testing::writeFile(dir.path() / "a.csv", std::string(
      "family,seed,followers,formation_time_checked_s,formation_time_unchecked_s,ratio,contact_steps,contact_pairs,"
      "contact_pairs_unchecked,min_clearance_m,worst_step_queries,worst_step_cpu_ms\ncar-scattered-straight-4,3,4,1,1,1,0,0,0,1,1,1\n"));
  fs::copy_file(dir.path() / "a.csv", dir.path() / "b.csv");
  const std::vector<Case> cases = {
      {{"--size", "0"}, "--size: must be a whole number from 1 to 1000, got '0'"},
      {{"--start", "diagonal"}, "--start: must be scattered or packed, got 'diagonal'"},
      {{"--vehicle", "boat"}, "--vehicle: must be car or aircraft"},
      {{"--leader", "loop"}, "--leader: must be straight or turning"},
      {{"--seeds", "5-1"}, "--seeds: must be A-B with whole numbers A <= B"},
      {{"--shard", "3/2"}, "--shard: must be K/N with whole numbers 1 <= K <= N"},
      {{"--shard", "1"}, "--shard: must be K/N"},
      {{"--duration", "-4"}, "--duration: must be a time in (0, 3600] s, got '-4'"},
      {{"--threads", "x"}, "--threads: must be a whole number from 0 to 256"},
      {{"--inflation-scale", "0"}, "--inflation-scale: must be a number in (0, 4] (the inflation fraction 0.25 times it is at most 1), got '0'"},
      {{"--inflation-scale", "4.5"}, "--inflation-scale: must be a number in (0, 4]"},
      {{"--inflation-scale", "nan"}, "--inflation-scale: must be a number in (0, 4]"},
      {{"--plan-budget", "0"}, "--plan-budget: must be a whole number from 1 to 1000000, got '0'"},
      {{"--plan-budget", "2.5"}, "--plan-budget: must be a whole number from 1 to 1000000"},
      {{"--parallel-min-followers", "0"}, "--parallel-min-followers: must be a whole number from 1 to 1000000000"},
      {{"--runs", "r.csv"}, "--runs: only with formation_sweep robust"},
      {{"robust", "--shard", "1/2"}, "--shard: robust compares whole seed ranges"},
      {{"robust", "--plan-budget", "-1"}, "--plan-budget: must be a whole number"},
      {{"robust", "--runs", "no/such/folder/r.csv", "--seeds", "1"}, "cannot write 'no/such/folder/r.csv.partial' (--runs)"},
      {{"--bogus"}, "unknown option '--bogus'"},
      {{"scene.json"}, "unexpected argument 'scene.json'"},
      {{"--out", "no/such/folder/x.csv", "--seeds", "1"}, "cannot write 'no/such/folder/x.csv.partial' (--out)"},
      {{"merge", "out.csv"}, "merge needs OUT.csv and at least one IN.csv"},
      {{"merge", "out.csv", "missing.csv"}, "missing.csv: cannot read it"},
      {{"merge", "out.csv", "other.csv"}, "other.csv: line 1: not a formation_sweep CSV"},
      {{"merge", "out.csv", "a.csv", "b.csv"}, "b.csv: line 2: scene car-scattered-straight-4,3 is also in a.csv: line 2"},
  };
  for (const Case& c : cases) {
    const auto r = formations::testing::runProgram(kSweep, c.args, dir.path());
    EXPECT_EQ(r.exitCode, 2) << c.args[0] << "\n" << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << "expected '" << c.says << "' in:\n" << r.err;
  }
  EXPECT_FALSE(fs::exists(dir.path() / "out.csv"));
  EXPECT_FALSE(fs::exists(dir.path() / "r.csv"));
}

// The median as the robustness goal means it: a scene not in formation (empty time) counts as
// infinitely slow; an even count takes the mean of the middle two; infinite gives none.
std::optional<double> medianOf(std::vector<std::string> times) {
  std::vector<double> t;
  for (const std::string& s : times) t.push_back(s.empty() ? std::numeric_limits<double>::infinity() : std::stod(s));
  std::sort(t.begin(), t.end());
  const double m = t.size() % 2 ? t[t.size() / 2] : (t[t.size() / 2 - 1] + t[t.size() / 2]) / 2;
  return std::isfinite(m) ? std::optional<double>(m) : std::nullopt;
}

TEST(Sweep, RobustSummaryAgreesWithASweepPerVariation) {
  TempDir dir;
  const std::vector<std::string> family = {"--size", "5", "--start", "packed", "--seeds", "1-2", "--duration", "20"};
  auto run = [&](std::vector<std::string> head, std::vector<std::string> tail) {
    head.insert(head.end(), family.begin(), family.end());
    head.insert(head.end(), tail.begin(), tail.end());
    return formations::testing::runProgram(kSweep, head, dir.path());
  };
  const auto robust = run({"robust"}, {"--out", "summary.csv", "--runs", "runs.csv", "--write-scenes", "scenes"});
  const std::vector<std::string> summary = linesOf(dir.path() / "summary.csv");
  const std::vector<std::string> runs = linesOf(dir.path() / "runs.csv");
  ASSERT_EQ(summary.size(), 7u) << robust.err;
  ASSERT_EQ(runs.size(), 13u) << robust.err;
  std::map<std::pair<std::string, std::string>, std::vector<std::string>> runOf;  // (variation, seed) -> fields
  for (std::size_t k = 1; k < runs.size(); ++k) {
    const auto f = formations::testing::csvFields(runs[k]);
    ASSERT_EQ(f.size(), 15u) << runs[k];
    runOf[{f[0], f[2]}] = f;
  }

  // Each variation by the flags that give it, as a sweep of its own (checked and unchecked runs).
  struct Variation {
    std::string name;
    std::vector<std::string> flags;
    std::string budget, threads;
    double inflation;
  };
  const std::vector<Variation> variations = {
      {"baseline", {}, "6", "1", 0.25},
      {"inflation_x0.9", {"--inflation-scale", "0.9"}, "6", "1", 0.225},
      {"inflation_x1.1", {"--inflation-scale", "1.1"}, "6", "1", 0.275},
      {"budget_half", {"--plan-budget", "3"}, "3", "1", 0.25},
      {"budget_double", {"--plan-budget", "12"}, "12", "1", 0.25},
      {"threads_2", {"--threads", "2", "--parallel-min-followers", "1"}, "6", "2", 0.25},
  };
  std::vector<std::vector<std::vector<std::string>>> rows;  // variation -> seed -> the sweep's fields
  for (const Variation& v : variations) {
    SCOPED_TRACE(v.name);
    std::vector<std::string> tail = v.flags;
    tail.insert(tail.end(), {"--out", v.name + ".csv"});
    const auto sweep = run({}, tail);
    const std::vector<std::string> lines = linesOf(dir.path() / (v.name + ".csv"));
    ASSERT_EQ(lines.size(), 3u) << sweep.err;
    rows.emplace_back();
    for (std::size_t k = 1; k < lines.size(); ++k) {
      const auto f = formations::testing::csvFields(lines[k]);
      rows.back().push_back(f);
      const auto& r = runOf.at({v.name, f[1]});
      EXPECT_EQ(r[3], "5");
      EXPECT_EQ(r[4], v.budget);
      EXPECT_NEAR(std::stod(r[5]), v.inflation, 1e-12);
      // δ: the fraction of the cars' half-width 0.9 m, or less where the packing caps it.
      EXPECT_GT(std::stod(r[6]), 0.0);
      EXPECT_LE(std::stod(r[6]), v.inflation * 0.9 * (1 + 1e-9));
      EXPECT_EQ(r[7], v.threads);
      EXPECT_EQ(r[9], f[3]) << "formation time, seed " << f[1];
      EXPECT_EQ(r[10], f[6]) << "contact steps, seed " << f[1];
      EXPECT_EQ(r[11], f[7]) << "contact pairs, seed " << f[1];
      EXPECT_EQ(r[12], f[9]) << "clearance, seed " << f[1];
    }
  }
  // Threads change no bit of a run: the rows on the pool are the baseline's.
  for (const std::string seed : {"1", "2"}) {
    const auto &a = runOf.at({"baseline", seed}), &b = runOf.at({"threads_2", seed});
    for (int c : {6, 9, 10, 11, 12, 13}) EXPECT_EQ(a[c], b[c]) << "seed " << seed << " field " << c;
    // A smaller fraction never gives a larger δ (the cap is a minimum), nor a larger one a smaller.
    EXPECT_LE(std::stod(runOf.at({"inflation_x0.9", seed})[6]), std::stod(a[6]));
    EXPECT_GE(std::stod(runOf.at({"inflation_x1.1", seed})[6]), std::stod(a[6]));
  }

  // The summary, computed here from the sweeps' rows.
  bool allWithin = true;
  for (std::size_t v = 0; v < variations.size(); ++v) {
    SCOPED_TRACE(variations[v].name);
    const auto s = formations::testing::csvFields(summary[v + 1]);
    ASSERT_EQ(s.size(), 13u) << summary[v + 1];
    EXPECT_EQ(s[0], variations[v].name);
    int successes = 0, baseSuccesses = 0, lost = 0;
    std::vector<std::string> times, baseTimes;
    for (std::size_t k = 0; k < rows[v].size(); ++k) {
      const bool ok = !rows[v][k][3].empty() && rows[v][k][7] == "0";
      const bool baseOk = !rows[0][k][3].empty() && rows[0][k][7] == "0";
      successes += ok;
      baseSuccesses += baseOk;
      lost += baseOk && !ok;
      times.push_back(rows[v][k][3]);
      baseTimes.push_back(rows[0][k][3]);
    }
    EXPECT_EQ(s[5], "2");
    EXPECT_EQ(s[6], std::to_string(successes));
    EXPECT_EQ(s[7], std::to_string(baseSuccesses));
    EXPECT_EQ(s[8], std::to_string(lost));
    const auto median = medianOf(times), baseMedian = medianOf(baseTimes);
    if (median) {
      EXPECT_NEAR(std::stod(s[9]), *median, 1e-6 * *median);
    } else {
      EXPECT_TRUE(s[9].empty());
    }
    if (baseMedian) {
      EXPECT_NEAR(std::stod(s[10]), *baseMedian, 1e-6 * *baseMedian);
    }
    std::optional<double> change;
    if (median && baseMedian) change = 100.0 * (*median / *baseMedian - 1.0);
    if (change) {
      EXPECT_NEAR(std::stod(s[11]), *change, 1e-6);
    } else {
      EXPECT_TRUE(s[11].empty());
    }
    const bool within = lost == 0 && change && std::abs(*change) <= 15.0;
    EXPECT_EQ(s[12], within ? "yes" : "no");
    allWithin = allWithin && within;
  }
  EXPECT_EQ(robust.exitCode, allWithin ? 0 : 6) << robust.err;

  // A variation's scene carries its settings and runs alone to the same formation time.
  const fs::path half = dir.path() / "scenes" / "car-packed-straight-5-seed1-budget_half.json";
  const Json scene = Json::parse(std::ifstream(half));
  EXPECT_EQ(scene["plan_budget"], 3);
  EXPECT_EQ(scene["collision_inflation"].get<double>(), 0.25);
  EXPECT_TRUE(scene["collision_checking"].get<bool>());
  const Json narrow = Json::parse(std::ifstream(dir.path() / "scenes" / "car-packed-straight-5-seed1-inflation_x0.9.json"));
  EXPECT_EQ(narrow["collision_inflation"].get<double>(), 0.9 * 0.25);
  const auto check = formations::testing::runProgram(FORMATIONS_CHECK_EXE, {half.string(), "--out", "alone"}, dir.path());
  ASSERT_TRUE(check.exitCode == 0 || check.exitCode == 3) << check.err;
  const Json alone = Json::parse(std::ifstream(dir.path() / "alone" / "summary.json"));
  const std::string time = runOf.at({"budget_half", "1"})[9];
  if (time.empty()) {
    EXPECT_TRUE(alone["formation_time"].is_null());
  } else {
    EXPECT_NEAR(alone["formation_time"].get<double>(), std::stod(time), 1e-6);
  }
}

}  // namespace
