#pragma once
// Helpers for Team tests: build teams in code and follow them with an independent reference.
#include <formations/team.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "reference_geometry.h"

namespace formations::testing {

inline VehicleType aircraftType(const std::string& name = "aircraft") {
  VehicleType t;
  t.name = name;
  t.limits = {30.0, 120.0, 0.01};
  t.length = 17.0;
  t.width = 17.0;
  t.height = 4.0;
  t.radius = 8.5;
  return t;
}

// Five followers in a vee with 60 m spacing, as in the paper's experiments.
inline Formation vee(double spacing = 60.0) {
  return {"vee", {{-spacing, spacing}, {-spacing, -spacing}, {-2 * spacing, 2 * spacing},
                  {-2 * spacing, -2 * spacing}, {-3 * spacing, 0.0}}};
}

inline TeamSpec basicSpec(std::shared_ptr<control::LeaderController> controller,
                          std::vector<Formation> formations = {vee()}) {
  TeamSpec s;
  s.vehicleTypes = {aircraftType()};
  s.leaderType = "aircraft";
  s.leaderPose = {100.0, -20.0, 0.3};
  s.controller = std::move(controller);
  s.formations = std::move(formations);
  for (std::size_t i = 0; i < s.formations.front().slots.size(); ++i) s.followers.push_back({"aircraft", std::nullopt});
  s.schedule = {{0.0, s.formations.front().name, 0.0, PProfile::kCubic}};
  return s;
}

// Follows a team step by step, rebuilding the leader's path from its applied controls only.
class Observer {
 public:
  explicit Observer(const Team& team)
      : ref_({team.leaderPose().x, team.leaderPose().y, team.leaderPose().theta}, team.leaderDistance()) {}
  void afterStep(const Team& team, double dt) {
    const control::Controls c = team.leaderControls();
    ref_.append(c.K, c.u * dt);
    d_ += c.u * dt;
    // The rebuilt path must pass through the leader's recorded pose: then d and the path are
    // as independent of the reported controls as the poses are.
    const RefPose end = ref_.poseAt(d_);
    const auto& l = team.leaderPose();
    leaderMismatch_ = std::max(leaderMismatch_, std::hypot(end.x - l.x, end.y - l.y));
  }
  // Largest distance between the rebuilt leader path's end and the leader's pose so far, m.
  double leaderMismatch() const { return leaderMismatch_; }
  // Distance from follower i to γ(d + p) + q·n(d + p) on the rebuilt path, for reference (p, q).
  double error(const Team& team, std::size_t i, double p, double q) const {
    double x, y;
    ref_.pointAt(d_ + p, q, x, y);
    const auto& f = team.followers()[i].pose;
    return std::hypot(f.x - x, f.y - y);
  }
  double headingError(const Team& team, std::size_t i, double p) const {
    return wrap(team.followers()[i].pose.theta - ref_.poseAt(d_ + p).th);
  }
  double d() const { return d_; }
  const RefPath& path() const { return ref_; }

 private:
  RefPath ref_;
  double d_ = 0.0;
  double leaderMismatch_ = 0.0;
};

// Fails the test on any event of a kind not in `allowed`.
inline void expectOnlyEvents(const Team& team, std::set<EventKind> allowed) {
  for (int k = 0; k < static_cast<int>(EventKind::kCount); ++k) {
    const auto kind = static_cast<EventKind>(k);
    if (!allowed.count(kind)) {
      EXPECT_EQ(team.eventTotal(kind), 0) << "unexpected event " << toString(kind);
    }
  }
}

}  // namespace formations::testing
