// Telemetry CSV and run summary. Both are written under a temporary name and renamed when
// complete, so a reader never sees a half-written file under the final name.
#include <formations/scenario/telemetry.h>

#include "csv_number.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <stdexcept>

namespace formations::scenario {
namespace {

constexpr std::size_t kBufferBytes = std::size_t{1} << 20;  // flushed when this full
constexpr std::size_t kMaxRowBytes = 512;                  // 15 fields, each well under 32 bytes

using detail::appendNumber;

}  // namespace

GroundTruth groundTruth(const Team& team, std::size_t i) noexcept {
  const FollowerState& f = team.followers()[i];
  const double s = team.leaderDistance() + f.reference.p;
  const Eigen::Vector2d truth = team.path().pointAt(s, f.reference.q);
  GroundTruth g;
  g.errPos = std::hypot(f.pose.x - truth.x(), f.pose.y - truth.y());
  g.errTheta = geometry::wrapAngle(f.pose.theta - team.path().poseAt(s).theta);
  return g;
}

// ----------------------------------------------------------------------------- TelemetryWriter

namespace {

std::int64_t checkedEvery(std::int64_t every) {
  if (every < 1) throw std::invalid_argument("TelemetryWriter: every must be >= 1, got " + std::to_string(every));
  return every;
}

}  // namespace

TelemetryWriter::TelemetryWriter(std::filesystem::path path, TelemetryVehicles vehicles, std::int64_t every)
    : vehicles_(std::move(vehicles)), every_(checkedEvery(every)), file_(std::move(path), kBufferBytes) {
  file_.buffer().reserve(kBufferBytes + kMaxRowBytes);
  file_.buffer() += kTelemetryHeader;
  file_.buffer() += '\n';
}

void TelemetryWriter::write(const Team& team) {
  if (!file_.isOpen()) throw std::logic_error("TelemetryWriter::write after close(): " + path().string());
  if (team.stepCount() % every_ == 0) writeRows(team);
}

void TelemetryWriter::finish(const Team& team) {
  if (!file_.isOpen()) throw std::logic_error("TelemetryWriter::finish after close(): " + path().string());
  if (team.stepCount() != lastWritten_) writeRows(team);
  close();
}

void TelemetryWriter::writeRows(const Team& team) {
  const std::int64_t step = team.stepCount();
  const double t = team.time(), d = team.leaderDistance();
  lastWritten_ = step;
  std::string& b = file_.buffer();

  // step,t,id,role,mode,x,y,theta,u,K,d,p,q,err_pos,err_theta
  if (vehicles_.all || vehicles_.leader) {
    const geometry::Pose2& lp = team.leaderPose();
    const control::Controls& lc = team.leaderControls();
    appendNumber(b, step);
    b += ',';
    appendNumber(b, t);
    b += ",leader,leader,leader,";
    appendNumber(b, lp.x);
    b += ',';
    appendNumber(b, lp.y);
    b += ',';
    appendNumber(b, lp.theta);
    b += ',';
    appendNumber(b, lc.u);
    b += ',';
    appendNumber(b, lc.K);
    b += ',';
    appendNumber(b, d);
    b += ",0,0,0,0\n";
    ++rows_;
  }

  const auto& followers = team.followers();
  const std::size_t n = vehicles_.all ? followers.size() : vehicles_.followers.size();
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = vehicles_.all ? k : vehicles_.followers[k];
    if (i >= followers.size()) continue;
    const FollowerState& f = followers[i];
    const GroundTruth g = groundTruth(team, i);
    appendNumber(b, step);
    b += ',';
    appendNumber(b, t);
    b += ",f";
    appendNumber(b, static_cast<std::int64_t>(i));
    b += ",follower,";
    b += toString(f.mode);
    b += ',';
    appendNumber(b, f.pose.x);
    b += ',';
    appendNumber(b, f.pose.y);
    b += ',';
    appendNumber(b, f.pose.theta);
    b += ',';
    appendNumber(b, f.controls.u);
    b += ',';
    appendNumber(b, f.controls.K);
    b += ',';
    appendNumber(b, d);
    b += ',';
    appendNumber(b, f.reference.p);
    b += ',';
    appendNumber(b, f.reference.q);
    b += ',';
    appendNumber(b, g.errPos);
    b += ',';
    appendNumber(b, g.errTheta);
    b += '\n';
    ++rows_;
    file_.flushIfFull();
  }
}

void TelemetryWriter::close() { file_.close(); }

// ----------------------------------------------------------------------------- FormationTime

void FormationTime::observe(const Team& team) {
  const auto& fs = team.followers();
  const double t = team.time();
  if (!started_) {
    started_ = true;
    start_ = t;
  }
  if (lastNotStatic_.size() != fs.size()) {
    lastNotStatic_.resize(fs.size(), start_);
    notStaticNow_.resize(fs.size(), 0);
  }
  for (std::size_t i = 0; i < fs.size(); ++i) {
    const bool busy = fs[i].mode != FollowerMode::kStatic;
    notStaticNow_[i] = busy;
    if (busy) lastNotStatic_[i] = t;
  }
}

std::optional<double> FormationTime::acquiredAt(std::size_t i) const noexcept {
  if (i >= lastNotStatic_.size() || notStaticNow_[i]) return std::nullopt;
  return lastNotStatic_[i];
}

std::optional<double> FormationTime::formationTime() const noexcept {
  double latest = start_;
  for (std::size_t i = 0; i < lastNotStatic_.size(); ++i) {
    if (notStaticNow_[i]) return std::nullopt;
    latest = std::max(latest, lastNotStatic_[i]);
  }
  return latest;
}

// ----------------------------------------------------------------------------- SummaryBuilder

void SummaryBuilder::observe(const Team& team) {
  formation_.observe(team);
  const auto& fs = team.followers();
  if (followers_.size() != fs.size()) followers_.resize(fs.size());
  for (std::size_t i = 0; i < fs.size(); ++i) {
    const GroundTruth g = groundTruth(team, i);
    PerFollower& s = followers_[i];
    const double ep = g.errPos, et = std::abs(g.errTheta);
    s.maxErrPos = std::max(s.maxErrPos, ep);
    s.maxErrTheta = std::max(s.maxErrTheta, et);
    s.finalErrPos = ep;
    s.finalErrTheta = g.errTheta;
    switch (fs[i].mode) {
      case FollowerMode::kStatic:
        s.maxErrPosStatic = std::max(s.maxErrPosStatic, ep);
        s.maxErrThetaStatic = std::max(s.maxErrThetaStatic, et);
        break;
      case FollowerMode::kSwitching: s.maxErrPosSwitching = std::max(s.maxErrPosSwitching, ep); break;
      case FollowerMode::kAcquiring: s.maxErrPosAcquiring = std::max(s.maxErrPosAcquiring, ep); break;
    }
  }
  ++observed_;
}

double SummaryBuilder::maxErrPos(FollowerMode mode) const noexcept {
  double m = 0.0;
  for (const PerFollower& s : followers_)
    m = std::max(m, mode == FollowerMode::kStatic      ? s.maxErrPosStatic
                    : mode == FollowerMode::kSwitching ? s.maxErrPosSwitching
                                                       : s.maxErrPosAcquiring);
  return m;
}

double SummaryBuilder::maxErrTheta() const noexcept {
  double m = 0.0;
  for (const PerFollower& s : followers_) m = std::max(m, s.maxErrTheta);
  return m;
}

double SummaryBuilder::maxErrThetaStatic() const noexcept {
  double m = 0.0;
  for (const PerFollower& s : followers_) m = std::max(m, s.maxErrThetaStatic);
  return m;
}

void SummaryBuilder::write(const std::filesystem::path& path, const Team& team, const std::string& scenarioName,
                           std::int64_t contactSteps, std::int64_t contactPairs, double wallSeconds,
                           bool interrupted) const {
  using Json = nlohmann::ordered_json;
  Json j;
  j["scenario"] = scenarioName;
  j["interrupted"] = interrupted;
  j["steps"] = team.stepCount();
  j["simulated_time"] = team.time();
  j["leader_distance"] = team.leaderDistance();
  j["wall_time"] = wallSeconds;
  j["observed_states"] = observed_;

  double maxPos = 0.0, maxPosStatic = 0.0, maxPosSwitching = 0.0, maxTheta = 0.0;
  Json followers = Json::array();
  for (std::size_t i = 0; i < followers_.size(); ++i) {
    const PerFollower& s = followers_[i];
    Json f;
    f["id"] = "f" + std::to_string(i);
    f["max_err_pos"] = s.maxErrPos;
    f["final_err_pos"] = s.finalErrPos;
    f["max_err_theta"] = s.maxErrTheta;
    f["final_err_theta"] = s.finalErrTheta;
    f["max_err_pos_static"] = s.maxErrPosStatic;
    f["max_err_pos_switching"] = s.maxErrPosSwitching;
    f["max_err_pos_acquiring"] = s.maxErrPosAcquiring;
    f["max_err_theta_static"] = s.maxErrThetaStatic;
    const std::optional<double> acquired = formation_.acquiredAt(i);
    f["acquired_at"] = acquired ? Json(*acquired) : Json(nullptr);
    followers.push_back(std::move(f));
    maxPos = std::max(maxPos, s.maxErrPos);
    maxPosStatic = std::max(maxPosStatic, s.maxErrPosStatic);
    maxPosSwitching = std::max(maxPosSwitching, s.maxErrPosSwitching);
    maxTheta = std::max(maxTheta, s.maxErrTheta);
  }
  j["max_err_pos"] = maxPos;
  j["max_err_pos_static"] = maxPosStatic;
  j["max_err_pos_switching"] = maxPosSwitching;
  j["max_err_theta"] = maxTheta;
  j["max_err_theta_static"] = maxErrThetaStatic();
  const std::optional<double> formed = formation_.formationTime();
  j["formation_time"] = formed ? Json(*formed) : Json(nullptr);
  j["followers"] = std::move(followers);

  Json events = Json::object();
  for (int k = 0; k < static_cast<int>(EventKind::kCount); ++k) {
    const auto kind = static_cast<EventKind>(k);
    events[toString(kind)] = team.eventTotal(kind);
  }
  j["events"] = std::move(events);
  if (eventsDropped_ > 0) j["events_dropped"] = eventsDropped_;
  j["leader_clamped_steps"] = team.clampedSteps();
  j["lock_held_steps"] = team.lockHeldSteps();
  j["limit_violations"] = team.limitViolations();
  j["vehicle_contacts"] = {{"steps", contactSteps}, {"pairs", contactPairs}};

  // Non-finite numbers (none expected) would be written as null, which keeps the file valid JSON.
  detail::StagedFile file(path, 0);
  file.buffer() = j.dump(2) + "\n";
  file.close();
}

}  // namespace formations::scenario
