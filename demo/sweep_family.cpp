#include "sweep_family.h"

#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <vector>

namespace formations::demo {

namespace {

// A vehicle type of the sweep, its leader speed and the grid its formation uses.
struct Kind {
  const char* name;
  double uMin, uMax, kMax, length, width, height, radius;
  double leaderSpeed;         // m/s
  double across, along;       // slot spacing across and along the path, m
  double firstRow;            // p of the first row, m
  int perRow;                 // slots per row
  double packedAcross, packedAlong, packedX, packedY;  // packed block: centre spacing and first centre, m
};

const Kind& kindOf(SweepVehicle v) noexcept {
  static const Kind car{"car", 2.0, 15.0, 0.2, 4.5, 1.8, 1.5, 2.5, 8.0, 4.0, 8.0, -10.0, 5, 3.2, 6.5, -30.0, 0.0};
  static const Kind aircraft{"aircraft", 30.0, 120.0, 0.01, 17.0, 17.0, 4.0, 12.1, 60.0, 60.0, 60.0, -60.0, 7,
                             1.2 * 17.0, 1.35 * 17.0, -300.0, 200.0};
  return v == SweepVehicle::kCar ? car : aircraft;
}

std::string number(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", x);
  return b;
}

struct Placed {
  double x, y, theta;
};

// Random poses behind and beside the leader, three lengths apart (and from the leader), in a
// region that grows with the team.
std::vector<Placed> scattered(const Kind& k, int n, std::mt19937_64& rng) {
  const double scale = k.length / 17.0;
  const double depth = (200.0 + 25.0 * n) * scale, halfWidth = (150.0 + 6.0 * n) * scale;
  const double separation = 3.0 * k.length;
  std::uniform_real_distribution<double> x(-depth, -3.5 * k.length), y(-halfWidth, halfWidth), th(-1.3, 1.3);
  std::vector<Placed> placed;
  for (long attempts = 0; static_cast<int>(placed.size()) < n; ++attempts) {
    if (attempts > 10000000) throw std::runtime_error("sweep scene: no room for the scattered followers");
    const Placed p{x(rng), y(rng), 0.0};
    bool ok = std::hypot(p.x, p.y) >= separation;
    for (const Placed& q : placed) ok = ok && std::hypot(p.x - q.x, p.y - q.y) >= separation;
    if (!ok) continue;
    placed.push_back({p.x, p.y, th(rng)});
  }
  return placed;
}

// A block of rows of the grid's width, centres packedAcross and packedAlong apart, headings
// close to the leader's.
std::vector<Placed> packed(const Kind& k, int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> jitter(-1.0, 1.0);
  const bool car = k.length < 10.0;
  std::vector<Placed> placed;
  const double mid = (k.perRow - 1) / 2.0;
  for (int i = 0; i < n; ++i) {
    const double x = k.packedX - k.packedAlong * (i / k.perRow) + (car ? 0.0 : jitter(rng));
    const double y = k.packedY + k.packedAcross * (i % k.perRow - mid) + (car ? 0.0 : jitter(rng));
    const double theta = car ? 0.25 * jitter(rng) : 0.1 + 0.02 * jitter(rng);
    placed.push_back({x, y, theta});
  }
  return placed;
}

}  // namespace

std::string familyName(const SweepFamily& f) {
  return std::string(toString(f.vehicle)) + "-" + toString(f.start) + "-" + toString(f.leader) + "-" + std::to_string(f.followers);
}

const char* toString(SweepStart s) noexcept { return s == SweepStart::kScattered ? "scattered" : "packed"; }
const char* toString(SweepVehicle v) noexcept { return v == SweepVehicle::kCar ? "car" : "aircraft"; }
const char* toString(SweepLeader l) noexcept { return l == SweepLeader::kStraight ? "straight" : "turning"; }

std::optional<SweepStart> parseSweepStart(const std::string& s) noexcept {
  if (s == "scattered") return SweepStart::kScattered;
  if (s == "packed") return SweepStart::kPacked;
  return std::nullopt;
}
std::optional<SweepVehicle> parseSweepVehicle(const std::string& s) noexcept {
  if (s == "car") return SweepVehicle::kCar;
  if (s == "aircraft") return SweepVehicle::kAircraft;
  return std::nullopt;
}
std::optional<SweepLeader> parseSweepLeader(const std::string& s) noexcept {
  if (s == "straight") return SweepLeader::kStraight;
  if (s == "turning") return SweepLeader::kTurning;
  return std::nullopt;
}

std::string sweepScenarioJson(const SweepFamily& f, std::uint64_t seed, bool collisionChecking, const SweepSettings& settings) {
  const Kind& k = kindOf(f.vehicle);
  std::mt19937_64 rng(seed);
  const std::vector<Placed> poses = f.start == SweepStart::kScattered ? scattered(k, f.followers, rng) : packed(k, f.followers, rng);
  const double K = f.leader == SweepLeader::kStraight ? 0.0 : k.kMax / 10.0;
  std::string j = "{\n  \"name\": \"" + familyName(f) + "-seed" + std::to_string(seed) + "\",\n";
  j += "  \"dt\": " + number(1.0 / 60.0) + ",\n  \"duration\": " + number(f.duration) + ",\n";
  j += "  \"seed\": " + std::to_string(seed) + ",\n  \"threads\": " + std::to_string(settings.threads) + ",\n";
  j += "  \"parallel_min_followers\": " + std::to_string(settings.parallelMinFollowers) + ",\n";
  j += "  \"plan_budget\": " + std::to_string(settings.planBudget) + ",\n";
  j += std::string("  \"collision_checking\": ") + (collisionChecking ? "true" : "false") + ",\n";
  j += "  \"collision_inflation\": " + number(settings.inflationScale * kDefaultInflationFraction) + ",\n";
  j += "  \"vehicle_types\": {\"" + std::string(k.name) + "\": {\"u_min\": " + number(k.uMin) + ", \"u_max\": " + number(k.uMax) +
       ", \"K_max\": " + number(k.kMax) + ", \"length\": " + number(k.length) + ", \"width\": " + number(k.width) +
       ", \"height\": " + number(k.height) + ", \"radius\": " + number(k.radius) + "}},\n";
  j += "  \"leader\": {\"type\": \"" + std::string(k.name) + "\", \"pose\": [0, 0, 0], \"controller\": {\"kind\": \"script\", " +
       "\"segments\": [[" + number(f.duration + 1.0) + ", " + number(k.leaderSpeed) + ", " + number(K) + "]]}},\n";
  j += "  \"formations\": {\"grid\": [";
  const double mid = (k.perRow - 1) / 2.0;
  for (int i = 0; i < f.followers; ++i)
    j += std::string(i ? ", " : "") + "[" + number(k.firstRow - k.along * (i / k.perRow)) + ", " +
         number(k.across * (i % k.perRow - mid)) + "]";
  j += "]},\n  \"followers\": [\n";
  for (std::size_t i = 0; i < poses.size(); ++i)
    j += "    {\"type\": \"" + std::string(k.name) + "\", \"pose\": [" + number(poses[i].x) + ", " + number(poses[i].y) + ", " +
         number(poses[i].theta) + "]}" + (i + 1 < poses.size() ? ",\n" : "\n");
  j += "  ],\n  \"schedule\": [{\"at\": 0, \"formation\": \"grid\"}]\n}\n";
  return j;
}

}  // namespace formations::demo
