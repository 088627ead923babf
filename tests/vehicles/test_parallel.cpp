// Parallel follower updates: a team stepped with 1, 2, 3 or 4 threads ends bit for bit in the
// same state with the same events, in static, switching and acquiring runs.
#include <formations/control/leader_controller.h>
#include <formations/team.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <thread>

#include "team_fixture.h"

using namespace formations;
namespace ft = formations::testing;

namespace {

std::shared_ptr<control::LeaderController> turningLeader() {
  // Straight, left, right, S-turns: every follower's arcs change several times per run.
  return std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{
      {2.0, 60.0, 0.0}, {3.0, 70.0, 0.002}, {2.5, 55.0, -0.003}, {1.0, 80.0, 0.0}, {4.0, 65.0, 0.0015}});
}

// n followers on a grid of rows 60 m apart and columns 40 m apart; `mirror` flips q.
Formation grid(const std::string& name, std::size_t n, bool mirror = false) {
  Formation f{name, {}};
  for (std::size_t i = 0; i < n; ++i) {
    const double row = static_cast<double>(i / 8 + 1), column = static_cast<double>(i % 8) - 3.5;
    f.slots.push_back({-60.0 * row, (mirror ? -40.0 : 40.0) * column});
  }
  return f;
}

enum class Kind { kStatic, kSwitching, kAcquiring };

TeamSpec spec(Kind kind, int threads) {
  constexpr std::size_t kFollowers = 37;  // not a multiple of any chunk count
  TeamSpec s = ft::basicSpec(turningLeader(), {grid("grid", kFollowers), grid("mirror", kFollowers, true)});
  s.followers.assign(kFollowers, FollowerSpec{"aircraft", std::nullopt});
  s.threads = threads;
  s.parallelMinFollowers = 1;  // parallel even for this small team
  if (kind == Kind::kSwitching) {
    s.schedule.push_back({300.0, "mirror", 400.0, PProfile::kCubic});
    s.schedule.push_back({900.0, "grid", 250.0, PProfile::kLinear});
  }
  if (kind == Kind::kAcquiring) {
    // Every third follower starts off its slot, some far behind and across the path.
    for (std::size_t i = 0; i < kFollowers; i += 3)
      s.followers[i].pose = geometry::Pose2{100.0 - 80.0 * static_cast<double>(i % 7), -20.0 + 50.0 * static_cast<double>(i % 5) - 100.0, 0.3 + 0.05 * static_cast<double>(i % 4)};
  }
  return s;
}

bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

struct Outcome {
  std::vector<FollowerState> followers;
  std::vector<Event> events;
  std::vector<control::Controls> leader;
  std::array<std::int64_t, static_cast<int>(EventKind::kCount)> totals{};
  int threads = 0;
};

Outcome run(Kind kind, int threads, int steps) {
  Team team(spec(kind, threads));
  Outcome r;
  r.threads = team.threads();
  for (int k = 0; k < steps; ++k) {
    team.step(1.0 / 60.0);
    r.leader.push_back(team.leaderControls());
    r.events.insert(r.events.end(), team.events().begin(), team.events().end());
    team.clearEvents();
  }
  r.followers = team.followers();
  for (int k = 0; k < static_cast<int>(EventKind::kCount); ++k) r.totals[k] = team.eventTotal(static_cast<EventKind>(k));
  return r;
}

void expectIdentical(const Outcome& a, const Outcome& b) {
  ASSERT_EQ(a.followers.size(), b.followers.size());
  for (std::size_t i = 0; i < a.followers.size(); ++i) {
    const FollowerState& x = a.followers[i];
    const FollowerState& y = b.followers[i];
    EXPECT_TRUE(same(x.pose.x, y.pose.x) && same(x.pose.y, y.pose.y) && same(x.pose.theta, y.pose.theta)) << "follower " << i;
    EXPECT_TRUE(same(x.controls.u, y.controls.u) && same(x.controls.K, y.controls.K)) << "follower " << i;
    EXPECT_TRUE(same(x.reference.p, y.reference.p) && same(x.reference.q, y.reference.q)) << "follower " << i;
    EXPECT_EQ(x.mode, y.mode) << "follower " << i;
  }
  ASSERT_EQ(a.leader.size(), b.leader.size());
  for (std::size_t k = 0; k < a.leader.size(); ++k)
    ASSERT_TRUE(same(a.leader[k].u, b.leader[k].u) && same(a.leader[k].K, b.leader[k].K)) << "step " << k + 1;
  ASSERT_EQ(a.events.size(), b.events.size());
  for (std::size_t k = 0; k < a.events.size(); ++k) {
    const Event& x = a.events[k];
    const Event& y = b.events[k];
    EXPECT_TRUE(x.kind == y.kind && x.step == y.step && x.follower == y.follower && same(x.t, y.t) &&
                same(x.value[0], y.value[0]) && same(x.value[1], y.value[1]))
        << "event " << k << ": " << toString(x.kind) << " / " << toString(y.kind);
  }
  EXPECT_EQ(a.totals, b.totals);
}

class ParallelDeterminism : public ::testing::TestWithParam<Kind> {};

TEST_P(ParallelDeterminism, ThreadCountChangesNoBit) {
  const int steps = 1500;  // 25 s: the switches and acquisitions start and end within it
  const Outcome one = run(GetParam(), 1, steps);
  EXPECT_EQ(one.threads, 1);
  for (int threads : {2, 3, 4}) {
    SCOPED_TRACE("threads = " + std::to_string(threads));
    const Outcome many = run(GetParam(), threads, steps);
    EXPECT_EQ(many.threads, threads);
    expectIdentical(one, many);
  }
  // The run did what its name says (so that the comparison covers that mode).
  if (GetParam() == Kind::kSwitching) {
    EXPECT_EQ(one.totals[static_cast<int>(EventKind::kSwitchEnded)], 2);
  }
  if (GetParam() == Kind::kAcquiring) {
    EXPECT_EQ(one.totals[static_cast<int>(EventKind::kAcquireCompleted)], 13);
  }
  for (const FollowerState& f : one.followers) EXPECT_EQ(f.mode, FollowerMode::kStatic);
  EXPECT_EQ(one.totals[static_cast<int>(EventKind::kLimitViolation)], 0);
}

INSTANTIATE_TEST_SUITE_P(Modes, ParallelDeterminism,
                         ::testing::Values(Kind::kStatic, Kind::kSwitching, Kind::kAcquiring),
                         [](const ::testing::TestParamInfo<Kind>& i) {
                           return i.param == Kind::kStatic ? "Static" : i.param == Kind::kSwitching ? "Switching" : "Acquiring";
                         });

TEST(Parallel, CopiesAndMovesGetTheirOwnThreads) {
  Team a(spec(Kind::kSwitching, 3));
  for (int k = 0; k < 300; ++k) a.step(1.0 / 60.0);
  Team b(a);  // a copy with its own pool
  EXPECT_EQ(b.threads(), 3);
  Team c(std::move(a));  // takes a's pool over
  EXPECT_EQ(c.threads(), 3);
  Team d(spec(Kind::kStatic, 1));
  d = b;  // copy assignment: a new pool of b's size
  EXPECT_EQ(d.threads(), 3);
  for (int k = 0; k < 600; ++k) {
    b.step(1.0 / 60.0);
    c.step(1.0 / 60.0);
    d.step(1.0 / 60.0);
  }
  for (std::size_t i = 0; i < b.followers().size(); ++i) {
    EXPECT_TRUE(same(b.followers()[i].pose.x, c.followers()[i].pose.x) && same(b.followers()[i].pose.y, c.followers()[i].pose.y));
    EXPECT_TRUE(same(b.followers()[i].pose.x, d.followers()[i].pose.x) && same(b.followers()[i].pose.y, d.followers()[i].pose.y));
  }
}

TEST(Parallel, DefaultIsOneThreadPerCoreAndSmallTeamsRunInline) {
  TeamSpec s = spec(Kind::kStatic, 0);
  s.parallelMinFollowers = 1;
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  EXPECT_EQ(Team(s).threads(), static_cast<int>(cores));
  s.parallelMinFollowers = 1000;  // 37 followers: no threads at all
  EXPECT_EQ(Team(s).threads(), 1);
}

TEST(Parallel, SetThreadsWhileRunningChangesNoBit) {
  // The thread count changed between steps (also to 0, one per core) in each mode, against the
  // same run on one thread throughout; a bad count throws and changes nothing.
  for (const Kind kind : {Kind::kSwitching, Kind::kAcquiring}) {
    Team moving(spec(kind, 1)), fixed(spec(kind, 1));
    const int counts[] = {2, 3, 1, 0, 4};
    Outcome a, b;
    for (int k = 0; k < 900; ++k) {
      if (k % 150 == 75) {
        const int threads = counts[(k / 150) % 5];
        moving.setThreads(threads);
        EXPECT_EQ(moving.threads(), threads == 0 ? static_cast<int>(std::max(1u, std::thread::hardware_concurrency())) : threads);
        EXPECT_THROW(moving.setThreads(k % 2 ? -1 : 257), ConfigError);
        EXPECT_EQ(moving.threads(), threads == 0 ? static_cast<int>(std::max(1u, std::thread::hardware_concurrency())) : threads);
      }
      moving.step(1.0 / 60.0);
      fixed.step(1.0 / 60.0);
      a.leader.push_back(moving.leaderControls());
      b.leader.push_back(fixed.leaderControls());
      a.events.insert(a.events.end(), moving.events().begin(), moving.events().end());
      b.events.insert(b.events.end(), fixed.events().begin(), fixed.events().end());
      moving.clearEvents();
      fixed.clearEvents();
    }
    a.followers = moving.followers();
    b.followers = fixed.followers();
    for (int k = 0; k < static_cast<int>(EventKind::kCount); ++k) {
      a.totals[k] = moving.eventTotal(static_cast<EventKind>(k));
      b.totals[k] = fixed.eventTotal(static_cast<EventKind>(k));
    }
    SCOPED_TRACE(kind == Kind::kSwitching ? "switching" : "acquiring");
    expectIdentical(a, b);
    EXPECT_GT(a.events.size(), 3u);
  }
}

TEST(Parallel, BadThreadCountNamesTheField) {
  for (int bad : {-1, 257}) {
    try {
      Team team(spec(Kind::kStatic, bad));
      ADD_FAILURE() << "threads = " << bad << " accepted";
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.path(), "threads");
    }
  }
}

}  // namespace
