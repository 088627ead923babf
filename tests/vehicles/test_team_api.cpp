// Team's API at its edges: steps it must refuse, and the bounded event store.
#include <formations/team.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <iterator>
#include <limits>

#include "team_fixture.h"

using namespace formations;
namespace ft = formations::testing;

namespace {

std::shared_ptr<control::LeaderController> turning() {
  return std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{1.0, 60.0, 0.002}});
}

bool samePose(const geometry::Pose2& a, const geometry::Pose2& b) {
  return std::memcmp(&a.x, &b.x, sizeof a.x) == 0 && std::memcmp(&a.y, &b.y, sizeof a.y) == 0 &&
         std::memcmp(&a.theta, &b.theta, sizeof a.theta) == 0;
}

}  // namespace

TEST(TeamStep, InvalidStepIsReportedAndNothingMoves) {
  TeamSpec spec = ft::basicSpec(turning());
  spec.followers[2].pose = geometry::Pose2{-400.0, 200.0, 0.3};  // one acquiring, too
  Team team(spec);
  for (int k = 0; k < 30; ++k) team.step(1.0 / 60.0);
  team.clearEvents();
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const double bad[] = {0.0, -0.0, -1.0 / 60.0, nan, inf, -inf, -std::numeric_limits<double>::denorm_min()};
  const geometry::Pose2 leader = team.leaderPose();
  const std::vector<FollowerState> followers = team.followers();
  const double t = team.time(), d = team.leaderDistance();
  for (const double dt : bad) {
    team.step(dt);
    ASSERT_EQ(team.events().size(), 1u) << dt;
    const Event& e = team.events().back();
    EXPECT_EQ(e.kind, EventKind::kInvalidStep) << dt;
    EXPECT_EQ(e.follower, -1);
    EXPECT_TRUE(std::isnan(dt) ? std::isnan(e.value[0]) : e.value[0] == dt) << dt;
    team.clearEvents();
    EXPECT_EQ(team.stepCount(), 30);
    EXPECT_EQ(team.time(), t);
    EXPECT_EQ(team.leaderDistance(), d);
    EXPECT_TRUE(samePose(team.leaderPose(), leader));
    for (std::size_t i = 0; i < followers.size(); ++i) EXPECT_TRUE(samePose(team.followers()[i].pose, followers[i].pose)) << i;
  }
  EXPECT_EQ(team.eventTotal(EventKind::kInvalidStep), static_cast<std::int64_t>(std::size(bad)));
  // The next valid step goes on as if nothing had happened: the same as a team that never saw them.
  Team clean(spec);
  for (int k = 0; k < 31; ++k) clean.step(1.0 / 60.0);
  team.step(1.0 / 60.0);
  EXPECT_EQ(team.stepCount(), 31);
  EXPECT_TRUE(samePose(team.leaderPose(), clean.leaderPose()));
  for (std::size_t i = 0; i < followers.size(); ++i) EXPECT_TRUE(samePose(team.followers()[i].pose, clean.followers()[i].pose)) << i;
}

TEST(TeamEvents, TheStoreIsBoundedAndCountsWhatItDrops) {
  Team team(ft::basicSpec(turning()));
  const std::int64_t n = 10000;
  for (std::int64_t k = 0; k < n; ++k) team.step(-1.0);  // one invalid_step event each
  const auto kept = static_cast<std::int64_t>(team.events().size());
  EXPECT_LT(kept, n) << "the store is bounded";
  EXPECT_GE(kept, 1000) << "but holds a useful number";
  EXPECT_EQ(kept + team.droppedEvents(), n) << "every event is kept or counted as dropped";
  EXPECT_EQ(team.eventTotal(EventKind::kInvalidStep), n) << "the totals count every event";
  for (const Event& e : team.events()) ASSERT_EQ(e.kind, EventKind::kInvalidStep);
  // Full: ten more are dropped, and counted.
  for (int k = 0; k < 10; ++k) team.step(-1.0);
  EXPECT_EQ(static_cast<std::int64_t>(team.events().size()), kept);
  EXPECT_EQ(team.droppedEvents(), n - kept + 10);
  team.clearEvents();
  EXPECT_TRUE(team.events().empty());
  team.step(-1.0);
  EXPECT_EQ(team.events().size(), 1u) << "room again after clearEvents()";
  EXPECT_EQ(team.eventTotal(EventKind::kInvalidStep), n + 11);
}

// team.h: droppedEvents() counts "events that did not fit in the bounded store since the last
// clearEvents()".
TEST(TeamEvents, DroppedEventsStartAgainAfterClearEvents) {
  Team team(ft::basicSpec(turning()));
  for (int k = 0; k < 10000; ++k) team.step(-1.0);
  ASSERT_GT(team.droppedEvents(), 0);
  team.clearEvents();
  EXPECT_EQ(team.droppedEvents(), 0);
}
