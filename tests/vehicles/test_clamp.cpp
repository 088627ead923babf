// The leader's admissible speed this step, rebuilt by brute force (every follower, every path
// segment under its projection point this step can reach) on random piecewise-constant leader
// paths, against the speed Team chose (which takes an O(vehicle types) path where the
// curvature is the same under the whole formation).
#include <formations/control/leader_controller.h>
#include <formations/team.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>

#include "team_fixture.h"

using namespace formations;
namespace ft = formations::testing;

namespace {

// Random requests: u anywhere around the admissible range (so the clamp bites), K held for a
// random number of steps (straight, within the bound, or beyond it).
class RandomLeader final : public control::LeaderController {
 public:
  explicit RandomLeader(std::uint64_t seed) : rng_(seed) {}
  control::Controls command(const control::LeaderState& st, double) noexcept override {
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    if (hold_-- <= 0) {
      hold_ = static_cast<int>(1 + 400 * uniform(rng_) * uniform(rng_));
      const double r = uniform(rng_);
      K_ = r < 0.3 ? 0.0 : (2.0 * uniform(rng_) - 1.0) * st.curvatureBound * (r < 0.9 ? 1.0 : 3.0);
    }
    last_ = {st.speedMin * 0.5 + uniform(rng_) * (st.speedMax * 1.5 - st.speedMin * 0.5), K_};
    return last_;
  }
  control::Controls last_;

 private:
  std::mt19937_64 rng_;
  int hold_ = 0;
  double K_ = 0.0;
};

// The curvatures under [sa, sb) on the path as it is before the step, plus the new segment's K
// where the window reaches past the leader; the prehistory is straight and the newest segment
// holds up to the leader's position.
std::pair<double, double> curvatureRange(const geometry::LeaderPath& path, double sa, double sb, double Knew, bool& varies) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  if (sb > path.endS()) lo = hi = Knew;
  for (auto j = path.firstIndex() - 1; j < path.endIndex(); ++j) {
    const geometry::PathSegment seg = path.segment(j);
    const double begin = j < path.firstIndex() ? -std::numeric_limits<double>::infinity() : seg.s0;
    const double end = j + 1 == path.endIndex() ? std::numeric_limits<double>::infinity()
                                                : (j < path.firstIndex() ? path.beginS() : seg.endS());
    if (begin < sb && end > sa) {
      lo = std::min(lo, seg.K);
      hi = std::max(hi, seg.K);
    }
  }
  varies = varies || lo != hi;
  return {lo, hi};
}

TEST(ClampLeader, MatchesBruteForceOnRandomPaths) {
  int constantSteps = 0, varyingSteps = 0, clampedSteps = 0;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    auto leader = std::make_shared<RandomLeader>(seed);
    // Two vehicle types with different limits, 24 followers over 5 rows (p down to −150 m).
    TeamSpec s = ft::basicSpec(leader, {Formation{"f", {}}});
    VehicleType slow = ft::aircraftType("slow");
    slow.limits = {25.0, 100.0, 0.012};
    s.vehicleTypes.push_back(slow);
    // Slots drawn at random (the first beside the leader): small bodies, so that no two
    // footprints overlap (the team refuses those) and clearance does not bind the curvature.
    for (VehicleType& t : s.vehicleTypes) t.length = t.width = t.radius = 0.01;
    s.followers.clear();
    std::mt19937_64 rng(100 + seed);
    std::uniform_real_distribution<double> q(-120.0, 120.0);
    for (int i = 0; i < 24; ++i) {
      s.formations[0].slots.push_back({i == 0 ? -1.0 : -30.0 * (i / 5), i == 0 ? 0.0 : q(rng)});
      s.followers.push_back({i % 3 == 0 ? "slow" : "aircraft", std::nullopt});
    }
    s.threads = 1;
    Team team(std::move(s));
    const double dt = 1.0 / 60.0;
    const control::VehicleLimits& L = team.vehicleTypes()[team.leaderType()].limits;
    for (int k = 0; k < 6000; ++k) {
      // Before the step: the path and slots the clamp sees.
      const geometry::LeaderPath path = team.path();
      const double d = team.leaderDistance(), dMax = d + L.u_max * dt;
      const double Kc = team.admissible().curvatureBound();
      team.step(dt);
      ASSERT_TRUE(team.events().empty() || team.events().back().kind == EventKind::kLeaderClamped)
          << toString(team.events().back().kind);
      team.clearEvents();
      const control::Controls req = leader->last_;
      const double K = std::clamp(req.K, -Kc, Kc);
      control::SpeedInterval iv{L.u_min, L.u_max};
      bool varies = false;
      for (const FollowerState& f : team.followers()) {
        ASSERT_EQ(f.mode, FollowerMode::kStatic);
        const Slot& slot = team.formations()[0].slots[f.slot];
        const auto [kLo, kHi] = curvatureRange(path, d + slot.p, dMax + slot.p, K, varies);
        const double n1 = 1.0 - slot.q * kLo, n2 = 1.0 - slot.q * kHi;
        ASSERT_GT(std::min(n1, n2), 0.0);
        iv.restrictBy(team.vehicleTypes()[f.type].limits, std::min(n1, n2), std::max(n1, n2));
      }
      const double u = iv.empty() ? iv.lo : std::clamp(req.u, iv.lo, iv.hi);
      ASSERT_EQ(team.leaderControls().u, u) << "seed " << seed << ", step " << k + 1;
      ASSERT_EQ(team.leaderControls().K, K);
      (varies ? varyingSteps : constantSteps) += 1;
      clampedSteps += u != req.u ? 1 : 0;
    }
  }
  // Both the constant-curvature path and the general one were taken, and the clamp bit.
  EXPECT_GT(constantSteps, 2000);
  EXPECT_GT(varyingSteps, 1000);
  EXPECT_GT(clampedSteps, 5000);
}

}  // namespace
