// Slot assignment for the least total distance: minimumCostAssignment against brute force over
// every permutation (n <= 8), and the team's initial assignment against brute force over the
// slots' positions computed here (the straight prehistory behind the leader's start pose).
#include <formations/control/assignment.h>
#include <formations/team.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <vector>

#include "team_fixture.h"

using namespace formations;
namespace ft = formations::testing;

namespace {

using Matrix = std::vector<std::vector<double>>;

double total(const Matrix& cost, const std::vector<int>& columnOf) {
  double sum = 0.0;
  for (std::size_t r = 0; r < cost.size(); ++r) sum += cost[r][static_cast<std::size_t>(columnOf[r])];
  return sum;
}

// The least total over all n! permutations.
double bruteForce(const Matrix& cost) {
  std::vector<int> perm(cost.size());
  std::iota(perm.begin(), perm.end(), 0);
  double best = std::numeric_limits<double>::infinity();
  do {
    best = std::min(best, total(cost, perm));
  } while (std::next_permutation(perm.begin(), perm.end()));
  return best;
}

bool isPermutation(std::vector<int> v) {
  std::sort(v.begin(), v.end());
  for (std::size_t k = 0; k < v.size(); ++k)
    if (v[k] != static_cast<int>(k)) return false;
  return true;
}

}  // namespace

TEST(Assignment, MatchesBruteForceOverAllPermutations) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> real(0.0, 1000.0), coord(-500.0, 500.0);
  std::uniform_int_distribution<int> small(0, 3);  // many ties
  int matrices = 0, beatsIdentity = 0;
  for (std::size_t n = 1; n <= 8; ++n) {
    for (int trial = 0; trial < 12; ++trial) {
      Matrix cost(n, std::vector<double>(n));
      std::vector<Eigen::Vector2d> from(n), to(n);
      for (std::size_t k = 0; k < n; ++k) {
        from[k] = {coord(rng), coord(rng)};
        to[k] = {coord(rng), coord(rng)};
      }
      for (std::size_t r = 0; r < n; ++r)
        for (std::size_t c = 0; c < n; ++c)
          cost[r][c] = trial % 3 == 0 ? real(rng) : trial % 3 == 1 ? small(rng) : (from[r] - to[c]).norm();
      const std::vector<int> a = control::minimumCostAssignment(cost);
      ASSERT_EQ(a.size(), n);
      ASSERT_TRUE(isPermutation(a)) << "n " << n << " trial " << trial;
      const double best = bruteForce(cost);
      EXPECT_NEAR(total(cost, a), best, 1e-9 * (1.0 + best)) << "n " << n << " trial " << trial;
      std::vector<int> identity(n);
      std::iota(identity.begin(), identity.end(), 0);
      beatsIdentity += total(cost, identity) > best + 1e-9 ? 1 : 0;
      ++matrices;
    }
  }
  EXPECT_EQ(matrices, 96);
  EXPECT_GT(beatsIdentity, 60) << "most matrices need a real search";
}

TEST(Assignment, TeamStartsWithTheLeastTotalDistanceWithinEachType) {
  // Seven aircraft of two types at random poses acquiring a grid: the team trades slots within a
  // type. Its choice must be the least total distance from each follower to the position of the
  // slot it was given, over every permutation within each type.
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> x(-700.0, -50.0), y(-400.0, 400.0), th(-1.0, 1.0);
  for (int trial = 0; trial < 6; ++trial) {
    TeamSpec spec = ft::basicSpec(std::make_shared<control::ScriptController>(
                                      std::vector<control::ScriptSegment>{{1.0, 60.0, 0.0}}),
                                  {Formation{"grid", {}}});
    spec.vehicleTypes.push_back(ft::aircraftType("other"));
    spec.followers.clear();
    for (int k = 0; k < 7; ++k) {
      spec.formations[0].slots.push_back({-60.0 * (1 + k / 3), 60.0 * (k % 3 - 1)});
      spec.followers.push_back({k % 2 ? "other" : "aircraft", geometry::Pose2{x(rng), y(rng), th(rng)}});
    }
    const Team team(spec);
    // The slots at t = 0 on the straight prehistory through the leader's start pose.
    const geometry::Pose2 l = spec.leaderPose;
    auto slotPoint = [&](int s) {
      const Slot& sl = spec.formations[0].slots[static_cast<std::size_t>(s)];
      return Eigen::Vector2d(l.x + sl.p * std::cos(l.theta) - sl.q * std::sin(l.theta),
                             l.y + sl.p * std::sin(l.theta) + sl.q * std::cos(l.theta));
    };
    auto distance = [&](std::size_t i, int s) { return (spec.followers[i].pose->position() - slotPoint(s)).norm(); };
    double chosen = 0.0, best = 0.0;
    for (const char* type : {"aircraft", "other"}) {
      std::vector<std::size_t> group;
      std::vector<int> slots;
      for (std::size_t i = 0; i < spec.followers.size(); ++i)
        if (spec.followers[i].type == type) {
          group.push_back(i);
          slots.push_back(static_cast<int>(i));
          chosen += distance(i, team.followers()[i].slot);
        }
      // The team's slots for this type are a permutation of the type's own slots.
      std::vector<int> given;
      for (std::size_t i : group) given.push_back(team.followers()[i].slot);
      std::sort(given.begin(), given.end());
      EXPECT_EQ(given, slots) << "trial " << trial << ": slots traded across types";
      double least = std::numeric_limits<double>::infinity();
      do {
        double sum = 0.0;
        for (std::size_t k = 0; k < group.size(); ++k) sum += distance(group[k], slots[k]);
        least = std::min(least, sum);
      } while (std::next_permutation(slots.begin(), slots.end()));
      best += least;
    }
    EXPECT_NEAR(chosen, best, 1e-9 * best) << "trial " << trial;
    // Without assignment every follower keeps its own slot.
    spec.assignSlots = false;
    const Team fixed(spec);
    for (std::size_t i = 0; i < spec.followers.size(); ++i) EXPECT_EQ(fixed.followers()[i].slot, static_cast<int>(i));
  }
}
