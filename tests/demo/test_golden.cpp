// formation_check's golden files: the FNV-1a 64 hash against the specification's test vectors,
// a round trip through --write-golden and --golden, where a mismatch is located, and bad files.
#include "check_process.h"
#include "golden.h"

#include <gtest/gtest.h>

#include <string>

namespace {

using namespace formations::testing;
namespace fd = formations::demo;

constexpr int kPass = 0, kBadInput = 2, kGolden = 7;

ProgramResult check(const TempDir& dir, const fs::path& scenario, std::vector<std::string> args) {
  args.insert(args.begin(), scenario.string());
  return runProgram(FORMATIONS_CHECK_EXE, args, dir.path());
}

TEST(Golden, Fnv1a64MatchesTheSpecificationsTestVectors) {
  // draft-eastlake-fnv, test vectors for FNV-1a 64.
  EXPECT_EQ(fd::fnv1a64(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(fd::fnv1a64("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(fd::fnv1a64("foobar"), 0x85944171f73967e8ULL);
  // Continuing a hash is hashing the concatenation.
  EXPECT_EQ(fd::fnv1a64("bar", fd::fnv1a64("foo")), fd::fnv1a64("foobar"));
  EXPECT_EQ(fd::hex64(0x85944171f73967e8ULL), "85944171f73967e8");
  EXPECT_EQ(fd::hex64(0x0aULL), "000000000000000a");
}

TEST(Golden, WrittenThenCheckedPassesAndHashesTheWholeTelemetryFile) {
  TempDir dir;
  ProgramResult r = check(dir, scene("straight_line.json"), {"--write-golden", "g.golden", "--out", "run"});
  ASSERT_EQ(r.exitCode, kPass) << r.out << r.err;
  const std::string golden = readFile(dir.path() / "g.golden");
  const std::string hash = fd::hex64(fd::fnv1a64(readFile(dir.path() / "run" / "telemetry.csv")));
  EXPECT_NE(golden.find("\ntelemetry " + hash + "\n"), std::string::npos) << golden;
  EXPECT_NE(golden.find("#   formation_check straight_line.json --write-golden g.golden\n"), std::string::npos) << golden;
  EXPECT_NE(r.out.find("telemetry fnv1a64 " + hash), std::string::npos) << r.out;
  r = check(dir, scene("straight_line.json"), {"--golden", "g.golden"});
  EXPECT_EQ(r.exitCode, kPass) << r.out << r.err;
  // The committed golden of this scene (tests/demo/scenarios.cmake) is this build's.
  EXPECT_EQ(golden.substr(golden.find("formations-golden")), [] {
    const std::string committed = readFile(scene("straight_line.golden"));
    return committed.substr(committed.find("formations-golden"));
  }());
}

TEST(Golden, MismatchNamesEveryVehicleAndTheBlockWhereItsRowsFirstDiffer) {
  TempDir dir;
  ASSERT_EQ(check(dir, scene("straight_line.json"), {"--write-golden", "g.golden"}).exitCode, kPass);
  // The changed scene: the leader speeds up at t = 5 s, step 300; everything before is the same.
  const ProgramResult r = check(dir, scene("straight_line_changed.json"), {"--golden", "g.golden", "--out", "run"});
  ASSERT_EQ(r.exitCode, kGolden) << r.out << r.err;
  const std::int64_t steps = 600, block = (steps + 1 + 31) / 32, first = 300 / block;
  const std::vector<Row> rows = readTelemetry(dir.path() / "run" / "telemetry.csv");
  double t0 = -1.0, t1 = -1.0;
  for (const Row& row : rows) {
    if (row.step == first * block && t0 < 0) t0 = row.t;
    if (row.step == std::min(steps, (first + 1) * block - 1)) t1 = row.t;
  }
  for (const char* id : {"leader", "f0", "f1", "f2"}) {
    const std::string line = std::string("formation_check: FAIL golden: ") + id + " at t = " + g6(t0) +
                             " s: telemetry rows first differ in steps " + std::to_string(first * block) + "-" +
                             std::to_string((first + 1) * block - 1) + " (t = " + g6(t0) + "-" + g6(t1) + " s, and in " +
                             std::to_string(31 - first) + " later blocks) from the golden g.golden\n";
    EXPECT_NE(r.out.find(line), std::string::npos) << line << r.out;
  }
  EXPECT_NE(r.out.find("formation_check: FAIL straight-line: exit 7 (golden): golden 4\n"), std::string::npos) << r.out;
}

TEST(Golden, AnotherScenarioIsAMismatchNamingBoth) {
  TempDir dir;
  ASSERT_EQ(check(dir, scene("straight_line.json"), {"--write-golden", "g.golden"}).exitCode, kPass);
  const ProgramResult r = check(dir, scene("vee_acquire.json"), {"--golden", "g.golden"});
  ASSERT_EQ(r.exitCode, kGolden) << r.out;
  EXPECT_NE(r.out.find("FAIL golden: telemetry at t = 0 s: this run is scenario 'vee-acquire' of 1200 steps, the golden "
                       "g.golden is of 'straight-line' of 600 steps"),
            std::string::npos)
      << r.out;
}

TEST(Golden, BadFilesExitTwoNamingTheLine) {
  TempDir dir;
  ASSERT_EQ(check(dir, scene("straight_line.json"), {"--write-golden", "g.golden"}).exitCode, kPass);
  const std::string good = readFile(dir.path() / "g.golden");
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  const std::string hash = good.substr(good.find("\ntelemetry ") + 11, 16);
  struct Case {
    std::string text, message;
  };
  const std::vector<Case> cases = {
      {"", "g.golden: empty golden file"},
      {replaced("formations-golden 1", "formations-golden 2"), "g.golden:6: expected the first line 'formations-golden 1'"},
      {replaced("\ntelemetry " + hash, "\ntelemetry xyz"), "g.golden:11: 'telemetry' needs one hash of 16 lower-case hex digits"},
      {replaced("\nrows ", "\nrow "), "g.golden:9: unknown record 'row' (valid: scenario, steps, rows, block_steps, telemetry, vehicle)"},
      {replaced("\nvehicle f2 ", "\nvehicle f2 0123456789abcdef "), "g.golden:15: 'vehicle' needs an id and 32 hashes"},
      {good.substr(0, good.find("\ntelemetry ") + 1), "g.golden: incomplete golden file"},
  };
  for (const Case& c : cases) {
    writeFile(dir.path() / "g.golden", c.text);
    const ProgramResult r = check(dir, scene("straight_line.json"), {"--golden", "g.golden"});
    EXPECT_EQ(r.exitCode, kBadInput) << c.message << "\n" << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
  }
}

}  // namespace
