// The acquisition scheduler with a stub PlanChecker (no Bullet): the order in which acquiring
// followers plan, the planning budget of a step and the retry interval after a failure. The
// expected orders and steps are worked out by hand from the slots of each scene.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <vector>

#include "team_fixture.h"

namespace formations {
namespace {

using control::Controls;

// Curves conflict with the leader while `blocked`, else are free; every constant motion is
// free. Records which follower asked about a curve, and in which step.
class RecordingChecker final : public PlanChecker {
 public:
  std::optional<std::pair<int, double>> firstConflict(const Team& team, std::size_t follower,
                                                      const control::AcquisitionPlan&) override {
    calls.push_back({team.stepCount(), follower});  // the step being taken
    if (blocked) return std::make_pair(-1, team.leaderDistance() + 5.0);
    return std::nullopt;
  }
  std::optional<std::pair<int, double>> firstConflictMotion(const Team&, std::size_t, const Controls&, double) override {
    return std::nullopt;
  }
  // The first step after `after` in which some follower asked.
  std::int64_t firstStepAfter(std::int64_t after) const {
    for (const auto& [s, f] : calls)
      if (s > after) return s;
    return -1;
  }
  // Followers that asked in `step`, in the order they asked, each once.
  std::vector<std::size_t> askedIn(std::int64_t step) const {
    std::vector<std::size_t> out;
    for (const auto& [s, f] : calls)
      if (s == step && (out.empty() || out.back() != f)) out.push_back(f);
    return out;
  }
  bool blocked = false;
  std::vector<std::pair<std::int64_t, std::size_t>> calls;
};

// A leader driving straight along +x from the origin at 60 m/s; follower i starts 400 m behind
// slot i, heading along the path, so that every curve is a plain catch-up.
TeamSpec acquiringSpec(const std::vector<Slot>& slots) {
  TeamSpec s = testing::basicSpec(std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{1e6, 60.0, 0.0}}),
                                  {{"f", slots}});
  s.leaderPose = {0.0, 0.0, 0.0};
  s.followers.clear();
  for (const Slot& slot : slots) s.followers.push_back({"aircraft", geometry::Pose2{slot.p - 400.0, slot.q, 0.0}});
  return s;
}

constexpr double kDt = 1.0 / 60.0;

TEST(Scheduler, PlansFrontSlotsFirstThenTheInnerOnes) {
  // By hand: the row at p = −60 before the row at p = −120; within a row the smaller |q| first,
  // and follower 2 before follower 3 at equal |q|.
  const std::vector<Slot> slots = {{-120.0, 0.0}, {-60.0, 70.0}, {-60.0, -35.0}, {-60.0, 35.0}, {-120.0, -70.0}};
  RecordingChecker checker;
  Team team(acquiringSpec(slots));
  team.setPlanChecker(&checker);
  // (The first step's leader speed admits no curve: they plan when they retry.)
  while (checker.calls.empty() && team.stepCount() < 100) team.step(kDt);
  EXPECT_EQ(checker.askedIn(team.stepCount()), (std::vector<std::size_t>{2, 3, 1, 0, 4}));
  for (std::size_t i = 0; i < slots.size(); ++i) EXPECT_NE(team.acquisition(i), nullptr) << "follower " << i;
}

TEST(Scheduler, SearchesAtMostSixFirstCurvesAStep) {
  // Eight followers in one row: 0..7 at q = 0, ±35, ±70, ±105, 140, so by hand the order is
  // 0, 1, 2, ..., 7 (|q| ascending, the lower index first on ties).
  const std::vector<Slot> slots = {{-60.0, 0.0},   {-60.0, 35.0},  {-60.0, -35.0}, {-60.0, 70.0},
                                   {-60.0, -70.0}, {-60.0, 105.0}, {-60.0, -105.0}, {-60.0, 140.0}};
  RecordingChecker checker;
  checker.blocked = true;
  Team team(acquiringSpec(slots));
  team.setPlanChecker(&checker);
  while (checker.calls.empty() && team.stepCount() < 100) team.step(kDt);
  // The first one's search fails; the rest wait their turn behind it, all on a checked motion.
  EXPECT_EQ(checker.askedIn(team.stepCount()), (std::vector<std::size_t>{0}));
  checker.blocked = false;
  const std::int64_t blockedStep = team.stepCount();
  while (checker.firstStepAfter(blockedStep) < 0 && team.stepCount() < blockedStep + 100) team.step(kDt);
  const std::int64_t first = team.stepCount();
  // All retry in the same step, six of them with a search. Follower 6, beyond the budget,
  // keeps its safe motion and searches in the next step; follower 7 comes after 6, which has no
  // curve yet, so it waits its turn: it searches a retry interval (30 steps without) later.
  EXPECT_EQ(checker.askedIn(first), (std::vector<std::size_t>{0, 1, 2, 3, 4, 5}));
  for (std::size_t i : {6u, 7u}) EXPECT_EQ(team.acquisition(i), nullptr) << "follower " << i;
  team.step(kDt);
  EXPECT_EQ(checker.askedIn(first + 1), (std::vector<std::size_t>{6}));
  EXPECT_NE(team.acquisition(6), nullptr);
  while (team.stepCount() < first + 31) team.step(kDt);
  EXPECT_EQ(checker.firstStepAfter(first + 1), first + 31);
  EXPECT_EQ(checker.askedIn(first + 31), (std::vector<std::size_t>{7}));
  for (std::size_t i = 0; i < slots.size(); ++i) EXPECT_NE(team.acquisition(i), nullptr) << "follower " << i;
}

TEST(Scheduler, RetriesAFailedSearchAfterThirtyStepsWithout) {
  RecordingChecker checker;
  checker.blocked = true;
  Team team(acquiringSpec({{-60.0, 0.0}}));
  team.setPlanChecker(&checker);
  for (int k = 0; k < 200; ++k) team.step(kDt);
  std::vector<std::int64_t> steps;
  for (const auto& [s, f] : checker.calls)
    if (steps.empty() || steps.back() != s) steps.push_back(s);
  // After each failed search, 30 steps on its checked motion without one.
  ASSERT_GE(steps.size(), 5u);
  for (std::size_t k = 1; k < steps.size(); ++k) EXPECT_EQ(steps[k] - steps[k - 1], 31) << "search " << k;
  EXPECT_EQ(team.acquisition(0), nullptr);
  EXPECT_EQ(team.followers()[0].mode, FollowerMode::kAcquiring);
}

// Curves shorter than `minLength` (m of leader distance) conflict with the leader: a vehicle in
// the way of every short curve. Every constant motion is free.
class DetourChecker final : public PlanChecker {
 public:
  std::optional<std::pair<int, double>> firstConflict(const Team& team, std::size_t,
                                                      const control::AcquisitionPlan& plan) override {
    if (plan.length < minLength) return std::make_pair(-1, team.leaderDistance() + 5.0);
    return std::nullopt;
  }
  std::optional<std::pair<int, double>> firstConflictMotion(const Team&, std::size_t, const Controls&, double) override {
    return std::nullopt;
  }
  double minLength = 0.0;
};

// Steps until follower 0 has a curve (at most 100 steps) and returns it.
control::AcquisitionPlan firstCurve(Team& team) {
  while (team.acquisition(0) == nullptr && team.stepCount() < 100) team.step(kDt);
  EXPECT_NE(team.acquisition(0), nullptr);
  return team.acquisition(0) ? *team.acquisition(0) : control::AcquisitionPlan{};
}

// Leader distance (m) at which follower 0 is static within 1 cm of slot (−60, 0) on the
// straight path, stepping at most `steps` steps; infinity if it never is.
double arrival(Team& team, int steps) {
  for (int k = 0; k < steps; ++k) {
    team.step(kDt);
    const geometry::Pose2& f = team.followers()[0].pose;
    if (team.followers()[0].mode == FollowerMode::kStatic && std::hypot(f.x - (team.leaderPose().x - 60.0), f.y) < 0.01)
      return team.leaderDistance();
  }
  return std::numeric_limits<double>::infinity();
}

TEST(Scheduler, ReplacesADetourByAMuchShorterCurveOnceTheWayIsFree) {
  const TeamSpec spec = acquiringSpec({{-60.0, 0.0}});
  DetourChecker free;
  Team direct(spec);
  direct.setPlanChecker(&free);
  const control::AcquisitionPlan shortest = firstCurve(direct);
  // Every curve under five times the direct one conflicts: the search lengthens it to 6x.
  DetourChecker blocked;
  blocked.minLength = 5.0 * shortest.length;
  Team kept(spec), shortened(spec);
  kept.setPlanChecker(&blocked);
  DetourChecker opened = blocked;
  shortened.setPlanChecker(&opened);
  const control::AcquisitionPlan detour = firstCurve(kept);
  ASSERT_GE(detour.length, 5.0 * shortest.length);
  ASSERT_EQ(firstCurve(shortened).length, detour.length);
  // Two seconds later the way is free for `shortened` only.
  for (int k = 0; k < 120; ++k) {
    kept.step(kDt);
    shortened.step(kDt);
  }
  opened.minLength = 0.0;
  const double d = shortened.leaderDistance();
  const double remaining = detour.d0 + detour.length - d;
  // Within one retry interval (30 steps) it searches again and takes a much shorter curve.
  for (int k = 0; k < 31 && shortened.eventTotal(EventKind::kAcquireReplanned) == 0; ++k) shortened.step(kDt);
  ASSERT_EQ(shortened.eventTotal(EventKind::kAcquireReplanned), 1);
  ASSERT_NE(shortened.acquisition(0), nullptr);
  EXPECT_LT(shortened.acquisition(0)->length, 0.75 * remaining);
  // It is in its slot long before the detour would have brought it there; the blocked one
  // drives its detour to the end (the straight path's slot position, measured here).
  const double early = arrival(shortened, 20000);
  const double late = arrival(kept, 20000);
  EXPECT_LT(early, d + 0.5 * remaining);
  EXPECT_GT(late, detour.d0 + detour.length - 1.0);
  EXPECT_EQ(kept.eventTotal(EventKind::kAcquireReplanned), 0);
}

}  // namespace
}  // namespace formations
