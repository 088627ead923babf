// Scenario input that used to hurt or mislead: deep nesting (a crash and N² memory), values far
// beyond any sensible run accepted silently, and messages that named the wrong problem. Each
// case checks the JSON path and the words that say what would be valid.
#include <formations/scenario/scenario.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using formations::scenario::loadScenario;
using formations::scenario::parseScenario;
using formations::scenario::ScenarioError;
using Json = nlohmann::ordered_json;

Json valid() {
  return Json::parse(R"({
    "name": "input",
    "dt": 0.05,
    "duration": 2,
    "vehicle_types": {"car": {"u_min": 2, "u_max": 20, "K_max": 0.2, "length": 4, "width": 2, "radius": 2.3}},
    "leader": {"type": "car", "pose": [0, 0, 0], "controller": {"kind": "waypoints", "targets": [[100, 0]]}},
    "formations": {"vee": [[-8, 6], [-8, -6]]},
    "followers": [{"type": "car"}, {"type": "car"}],
    "schedule": [{"at": 0, "formation": "vee"}]
  })");
}

// The error parsing `text` gives, as (JSON path, what()); fails the test when it loads.
std::pair<std::string, std::string> errorOf(const std::string& text) {
  try {
    (void)parseScenario(text, "s.json");
  } catch (const ScenarioError& e) {
    return {e.jsonPath(), e.what()};
  }
  ADD_FAILURE() << "accepted: " << text.substr(0, 200);
  return {};
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST(ScenarioInput, ValidBaseLoads) { EXPECT_NO_THROW((void)parseScenario(valid().dump(), "s.json")); }

TEST(ScenarioInput, DeepNestingIsRefusedBeforeAnythingIsBuilt) {
  // 1e5 levels as the value of "name", more keys after it: a stack overflow in the JSON copy.
  const std::size_t n = 100000;
  const std::string deep = "{\"name\": " + std::string(n, '[') + std::string(n, ']') + ", \"dt\": 0.05}";
  const auto [path, what] = errorOf(deep);
  EXPECT_TRUE(has(what, "nested more than 64 levels deep")) << what;
  EXPECT_EQ(path.rfind("name[0][0]", 0), 0u) << path;
  // 1e6 unclosed brackets: memory grew with N² (24 GB); now refused at level 65.
  const auto [path2, what2] = errorOf(std::string(1000000, '['));
  EXPECT_TRUE(has(what2, "nested more than 64 levels deep")) << what2;
  // The kept fuzz regressions say the same (tests/fuzz/regressions/scenario).
  for (const char* file : {"deep_name_nesting.json", "deep_unclosed_brackets.json"}) {
    try {
      (void)loadScenario(fs::path(FORMATIONS_FUZZ_REGRESSIONS) / file);
      ADD_FAILURE() << file << " loaded";
    } catch (const ScenarioError& e) {
      EXPECT_TRUE(has(e.what(), "nested more than 64 levels deep")) << e.what();
    }
  }
}

TEST(ScenarioInput, NestingUpToTheCapIsLeftToTheSchema) {
  // 64 levels in all (the root object is the first): the schema speaks, not the depth cap.
  auto withName = [](std::size_t levels) {
    Json j = valid();
    j["name"] = Json::parse(std::string(levels, '[') + std::string(levels, ']'));
    return j.dump();
  };
  const auto [path, what] = errorOf(withName(63));
  EXPECT_FALSE(has(what, "nested")) << what;
  EXPECT_EQ(path, "name") << what;
  const std::string over = withName(64);
  EXPECT_TRUE(has(errorOf(over).second, "nested more than 64")) << errorOf(over).second;
}

TEST(ScenarioInput, NumbersThatAreNoIntegersSayWhy) {
  Json j = valid();
  j["seed"] = Json::parse("18446744073709551616");
  auto [path, what] = errorOf(j.dump());
  EXPECT_EQ(path, "seed");
  EXPECT_TRUE(has(what, "got number 18446744073709551616, beyond the largest integer 18446744073709551615")) << what;
  j = valid();
  j["seed"] = Json::parse("18446744073709551615");
  EXPECT_NO_THROW((void)parseScenario(j.dump(), "s.json")) << "the largest seed is one";

  j = valid();
  j["threads"] = Json::parse("2.0");
  std::tie(path, what) = errorOf(j.dump());
  EXPECT_EQ(path, "threads");
  EXPECT_TRUE(has(what, "number 2 written with a decimal point or an exponent (write it as 2)")) << what;
}

TEST(ScenarioInput, FilesThatAreNoJsonTextSaySo) {
  const fs::path dir = fs::temp_directory_path() / ("formations_input_" + std::to_string(::getpid()));
  fs::create_directories(dir / "folder.json");
  auto load = [&](const fs::path& p) -> std::string {
    try {
      (void)loadScenario(p);
    } catch (const ScenarioError& e) {
      return e.what();
    }
    return "loaded";
  };
  EXPECT_TRUE(has(load(dir / "folder.json"), "is a folder, not a scenario file")) << load(dir / "folder.json");

  const std::string text = valid().dump();
  std::string nul = text;
  nul.insert(20, 1, '\0');
  std::ofstream(dir / "nul.json", std::ios::binary) << nul;
  EXPECT_TRUE(has(load(dir / "nul.json"), "has a NUL byte at line 1, column 21 (byte 20)")) << load(dir / "nul.json");

  // UTF-16 LE with a byte order mark, and big-endian without one.
  std::string le = "\xff\xfe", be;
  for (char c : text) {
    le += c;
    le += '\0';
    be += '\0';
    be += c;
  }
  std::ofstream(dir / "le.json", std::ios::binary) << le;
  std::ofstream(dir / "be.json", std::ios::binary) << be;
  for (const char* f : {"le.json", "be.json"})
    EXPECT_TRUE(has(load(dir / f), "is UTF-16 (or UTF-32) encoded; a scenario is UTF-8 JSON text")) << load(dir / f);
  fs::remove_all(dir);
}

TEST(ScenarioInput, TheNameIsAShortPrintableTitle) {
  Json j = valid();
  j["name"] = std::string(257, 'n');
  auto [path, what] = errorOf(j.dump());
  EXPECT_EQ(path, "name");
  EXPECT_TRUE(has(what, "must be at most 256 bytes (a title), got a string of 257 bytes")) << what;
  j["name"] = std::string(256, 'n');
  EXPECT_NO_THROW((void)parseScenario(j.dump(), "s.json"));
  j["name"] = "red\x1b[31m alert";
  std::tie(path, what) = errorOf(j.dump());
  EXPECT_EQ(path, "name");
  EXPECT_TRUE(has(what, "must not contain control characters")) << what;
  EXPECT_TRUE(has(what, "byte 0x1b at offset 3")) << what;
  EXPECT_FALSE(has(what, "\x1b")) << "the message itself stays printable";
  j["name"] = "tab\there";
  EXPECT_TRUE(has(errorOf(j.dump()).second, "byte 0x09 at offset 3"));
  j["name"] = "caf\xc3\xa9 \xe2\x86\x92 ok";  // UTF-8 beyond ASCII is printable
  EXPECT_NO_THROW((void)parseScenario(j.dump(), "s.json"));
}

TEST(ScenarioInput, AStepLongerThanTheRunIsRefused) {
  Json j = valid();
  j["dt"] = 30;
  j["duration"] = 20;
  const auto [path, what] = errorOf(j.dump());
  EXPECT_EQ(path, "duration");
  EXPECT_TRUE(has(what, "must be at least one step long (dt = 30 s), got 20 s")) << what;
  j["duration"] = 30;  // exactly one step
  EXPECT_NO_THROW((void)parseScenario(j.dump(), "s.json"));
}

TEST(ScenarioInput, DistancesBeyondThePoseCapAreRefused) {
  Json j = valid();
  j["leader"]["controller"]["arrive_radius"] = 1e300;
  auto [path, what] = errorOf(j.dump());
  EXPECT_EQ(path, "leader.controller.arrive_radius");
  EXPECT_TRUE(has(what, "must be at most 1e9 m")) << what;
  j["leader"]["controller"]["arrive_radius"] = 1e9;
  EXPECT_NO_THROW((void)parseScenario(j.dump(), "s.json"));

  j = valid();
  j["disturbances"] = Json::parse(R"([{"t": 1, "follower": 0, "offset": [1e300, 0, 0]}])");
  std::tie(path, what) = errorOf(j.dump());
  EXPECT_EQ(path, "disturbances[0].offset");
  EXPECT_TRUE(has(what, "|dx|, |dy| <= 1e9 m")) << what;
  j["disturbances"] = Json::parse(R"([{"t": 1, "follower": 0, "offset": [0, 0, -1e10]}])");
  EXPECT_EQ(errorOf(j.dump()).first, "disturbances[0].offset");
  j["disturbances"] = Json::parse(R"([{"t": 1, "follower": 0, "offset": [1e9, -1e9, 0.5]}])");
  EXPECT_NO_THROW((void)parseScenario(j.dump(), "s.json"));
}

}  // namespace
