// formation_demo's exit codes end to end, and their precedence (README, "Exit codes"): 0, 1 when
// a tool ran and failed, 2, 3 on a contact, 4 on a limit violation (forced through the documented
// testing aid FORMATIONS_DEBUG_FORCE_LIMIT_VIOLATION), 130 and 143 on SIGINT and SIGTERM;
// 128 + signal over 4, 4 over 3, 3 or 4 over a failed tool.
#include "demo_process.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/stat.h>

#include <string>
#include <thread>

namespace {

using namespace formations::testing;
using Json = nlohmann::json;

// Two cars behind a straight leader; with `contact` the two sit 1 m apart sideways (2 m wide).
std::string scenario(double duration, bool contact) {
  Json j = twoCarsScenario(duration);
  j["name"] = "exit codes";
  if (contact) {
    j["formations"]["vee"] = Json::parse("[[-8, 1], [-8, 0]]");
    j["allow_overlapping_slots"] = true;  // the testing aid: such slots are refused otherwise
  }
  return j.dump();
}

const char* kForce = "FORMATIONS_DEBUG_FORCE_LIMIT_VIOLATION=";

DemoResult run(const TempDir& dir, bool contact, const std::vector<std::string>& env = {},
               std::vector<std::string> extra = {"--no-render"}) {
  writeFile(dir.path() / "s.json", scenario(1.0, contact));
  std::vector<std::string> args{"s.json", "--out", "run"};
  args.insert(args.end(), extra.begin(), extra.end());
  return runDemo(args, dir.path(), std::nullopt, env);
}

bool has(const DemoResult& r, const std::string& text) { return r.err.find(text) != std::string::npos; }

TEST(ExitCodes, ZeroTwoThreeAndFour) {
  {
    TempDir dir;
    const DemoResult r = run(dir, false);
    EXPECT_EQ(r.exitCode, 0) << r.err;
    EXPECT_FALSE(has(r, "LIMIT VIOLATION") || has(r, "VEHICLE CONTACT")) << r.err;
  }
  {
    TempDir dir;
    writeFile(dir.path() / "bad.json", "{\"name\": 1}");
    EXPECT_EQ(runDemo({"bad.json", "--out", "run"}, dir.path()).exitCode, 2);
    // The testing aid itself is validated like an argument.
    for (const char* bad : {"0", "-3", "x", "", "1.5"}) {
      const DemoResult r = run(dir, false, {std::string(kForce) + bad});
      EXPECT_EQ(r.exitCode, 2) << "'" << bad << "': " << r.err;
      EXPECT_TRUE(has(r, "FORMATIONS_DEBUG_FORCE_LIMIT_VIOLATION")) << r.err;
    }
  }
  {
    TempDir dir;
    const DemoResult r = run(dir, true);
    EXPECT_EQ(r.exitCode, 3) << r.err;
    EXPECT_TRUE(has(r, "VEHICLE CONTACT")) << r.err;
  }
  {
    TempDir dir;
    const DemoResult r = run(dir, false, {std::string(kForce) + "30"});
    EXPECT_EQ(r.exitCode, 4) << r.err;
    EXPECT_TRUE(has(r, "LIMIT VIOLATION forced at step 30")) << r.err;
    // Complete outputs all the same.
    const Json s = Json::parse(readFile(dir.path() / "run" / "summary.json"));
    EXPECT_EQ(s["steps"], 60);
    EXPECT_EQ(s["interrupted"], false);
    EXPECT_EQ(readTelemetry(dir.path() / "run" / "telemetry.csv").size(), 61u * 3u);
  }
  {
    // A step the run never reaches forces nothing.
    TempDir dir;
    EXPECT_EQ(run(dir, false, {std::string(kForce) + "61"}).exitCode, 0);
  }
}

TEST(ExitCodes, FourWinsOverThree) {
  TempDir dir;
  const DemoResult r = run(dir, true, {std::string(kForce) + "1"});
  EXPECT_EQ(r.exitCode, 4) << r.err;
  EXPECT_TRUE(has(r, "VEHICLE CONTACT")) << "both are reported: " << r.err;
  EXPECT_TRUE(has(r, "LIMIT VIOLATION")) << r.err;
}

TEST(ExitCodes, OneWhenAToolFailsUnlessAContactOrAViolationSaysMore) {
  // A gnuplot that runs and fails, the only program on PATH.
  TempDir dir;
  const fs::path bin = dir.path() / "bin";
  fs::create_directories(bin);
  writeFile(bin / "gnuplot", "#!/bin/sh\necho 'gnuplot: broken on purpose' >&2\nexit 1\n");
  ASSERT_EQ(::chmod((bin / "gnuplot").c_str(), 0755), 0);
  const std::string path = "PATH=" + bin.string();
  const DemoResult failed = run(dir, false, {path}, {"--no-render", "--plots"});
  EXPECT_EQ(failed.exitCode, 1) << failed.err;
  EXPECT_TRUE(has(failed, "gnuplot")) << failed.err;
  EXPECT_TRUE(fs::exists(dir.path() / "run" / "summary.json")) << "the run's own outputs are complete";
  EXPECT_EQ(run(dir, true, {path}, {"--no-render", "--plots"}).exitCode, 3);
  EXPECT_EQ(run(dir, false, {path, std::string(kForce) + "1"}, {"--no-render", "--plots"}).exitCode, 4);
  // A missing tool is no failure.
  const DemoResult missing = run(dir, false, {"PATH=" + (dir.path() / "empty").string()}, {"--no-render", "--plots"});
  EXPECT_EQ(missing.exitCode, 0) << missing.err;
}

// A run far longer than any test waits (2.16e8 steps; a few telemetry rows), signalled once it
// is stepping: its progress line (after a second of wall time) is in its stderr.
void expectSignalWins(int signo, int expected, bool contact, bool forced) {
  TempDir dir;
  writeFile(dir.path() / "long.json", scenario(3.6e6, contact));
  std::vector<std::string> env;
  if (forced) env.push_back(std::string(kForce) + "1");
  DemoProcess p({"long.json", "--out", "run", "--no-render", "--telemetry-every", "1000000"}, dir.path(), dir.path(), env);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (readFile(dir.path() / "demo.stderr").find(" steps/s") == std::string::npos &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  p.sendSignal(signo);
  const DemoResult r = p.wait();
  EXPECT_EQ(r.exitCode, expected) << r.err;
  EXPECT_TRUE(has(r, "interrupted by")) << r.err;
  if (contact) {
    EXPECT_TRUE(has(r, "VEHICLE CONTACT")) << "reported, though the signal decides the code: " << r.err;
  }
  if (forced) {
    EXPECT_TRUE(has(r, "LIMIT VIOLATION")) << r.err;
  }
  const Json s = Json::parse(readFile(dir.path() / "run" / "summary.json"));
  EXPECT_EQ(s["interrupted"], true);
  EXPECT_GT(s["steps"].get<long long>(), 1);
}

TEST(ExitCodes, SigintGives130OverContactAndViolation) {
  expectSignalWins(SIGINT, 130, false, false);
  expectSignalWins(SIGINT, 130, true, true);
}

TEST(ExitCodes, SigtermGives143OverContactAndViolation) {
  expectSignalWins(SIGTERM, 143, false, false);
  expectSignalWins(SIGTERM, 143, true, true);
}

}  // namespace
