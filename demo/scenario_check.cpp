#include "scenario_check.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace formations::demo {
namespace {

constexpr double kLimitSlack = 1e-9;  // relative, as the team's own limit test allows for rounding

std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// "u = 131 m/s, above u_max = 120 m/s" for the first bound that `u`, `K` break.
std::string breachText(double u, double K, double uLo, double uHi, double kMax) {
  if (!(u >= uLo * (1.0 - kLimitSlack))) return "u = " + number(u) + " m/s, below u_min = " + number(uLo) + " m/s";
  if (!(u <= uHi * (1.0 + kLimitSlack))) return "u = " + number(u) + " m/s, above u_max = " + number(uHi) + " m/s";
  return "K = " + number(K) + " 1/m, outside |K| <= K_max = " + number(kMax) + " 1/m";
}

}  // namespace

const char* toString(CheckKind kind) noexcept {
  switch (kind) {
    case CheckKind::kLimit: return "limit";
    case CheckKind::kContact: return "contact";
    case CheckKind::kFormation: return "formation";
    case CheckKind::kStaticError: return "static error";
    case CheckKind::kSwitchError: return "switch error";
    case CheckKind::kGolden: return "golden";
  }
  return "?";
}

ExitCode exitCodeOf(CheckKind kind) noexcept {
  switch (kind) {
    case CheckKind::kLimit: return kExitLimitBreach;
    case CheckKind::kContact: return kExitContact;
    case CheckKind::kFormation: return kExitFormationLate;
    case CheckKind::kStaticError:
    case CheckKind::kSwitchError: return kExitErrorBound;
    case CheckKind::kGolden: return kExitGoldenMismatch;
  }
  return kExitRuntime;
}

std::string formatFailure(const Failure& f) {
  return std::string("FAIL ") + toString(f.kind) + ": " + f.vehicle + " at t = " + number(f.t) + " s: " + f.text;
}

ExitCode exitCodeOf(const std::vector<Failure>& failures) noexcept {
  if (failures.empty()) return kExitPass;
  CheckKind first = failures.front().kind;
  for (const Failure& f : failures) first = std::min(first, f.kind);
  return exitCodeOf(first);
}

std::string vehicleName(bullet::VehicleId id) { return id < 0 ? std::string("leader") : "f" + std::to_string(id); }

// ----------------------------------------------------------------------------- RunObserver

RunObserver::RunObserver(const Team& team, const CheckSpec& spec)
    : static_(team.followers().size()), switching_(team.followers().size()), lastMode_(team.followers().size()),
      scale_(spec.limitsScale) {
  for (const VehicleType& type : team.vehicleTypes()) {
    const control::VehicleLimits& l = type.limits;
    const double centre = 0.5 * (l.u_min + l.u_max), half = 0.5 * (l.u_max - l.u_min);
    Band b;
    b.uLo = scale_ == 1.0 ? l.u_min : centre - scale_ * half;
    b.uHi = scale_ == 1.0 ? l.u_max : centre + scale_ * half;
    b.kMax = scale_ * l.K_max;
    limits_.push_back(b);
  }
}

void RunObserver::observe(const Team& team, const std::vector<bullet::VehicleContact>& contacts, double contactTime) {
  const double t = team.time();
  endTime_ = t;
  formation_.observe(team);
  const auto& fs = team.followers();
  bool breach = false;
  for (std::size_t i = 0; i < fs.size() && i < static_.size(); ++i) {
    const FollowerState& f = fs[i];
    lastMode_[i] = f.mode;
    const double e = scenario::groundTruth(team, i).errPos;
    Extreme* x = f.mode == FollowerMode::kStatic ? &static_[i] : f.mode == FollowerMode::kSwitching ? &switching_[i] : nullptr;
    // A NaN error (never expected) is kept as the largest: the bound check then fails on it.
    if (x && (!x->seen || e > x->value || (std::isnan(e) && !std::isnan(x->value)))) *x = {e, t, true};
    // The checker's own test of the controls the follower ended the step with.
    if (team.stepCount() == 0) continue;
    const Band& b = limits_[static_cast<std::size_t>(f.type)];
    const double u = f.controls.u, K = f.controls.K;
    const bool inside = u >= b.uLo * (1.0 - kLimitSlack) && u <= b.uHi * (1.0 + kLimitSlack) &&
                        std::abs(K) <= b.kMax * (1.0 + kLimitSlack);
    if (!inside) {
      breach = true;
      Breach& r = breaches_[i];
      if (r.count == 0 || t < r.t) {
        r.t = t;
        r.text = breachText(u, K, b.uLo, b.uHi, b.kMax) +
                 (scale_ == 1.0 ? std::string() : " (limits scaled by --debug-limits-scale " + number(scale_) + ")");
      }
      ++r.count;
    }
  }
  breachSteps_ += breach;
  // The team's own limit test covers every piece of every step (events).
  for (const Event& e : team.events()) {
    if (e.kind != EventKind::kLimitViolation || e.follower < 0) continue;
    Breach& r = breaches_[static_cast<std::size_t>(e.follower)];
    // Earlier than the checker's own find, or at the same step: the team saw the piece itself.
    if (r.count == 0 || e.t <= r.t) {
      r.t = e.t;
      r.text = "a control piece (u = " + number(e.value[0]) + " m/s, K = " + number(e.value[1]) +
               " 1/m) left the vehicle's limits (the team's own test of every piece)";
    }
    ++r.count;
  }
  teamViolations_ = team.limitViolations();
  observeContacts(contacts, contactTime);
}

void RunObserver::observeContacts(const std::vector<bullet::VehicleContact>& contacts, double t) {
  for (const bullet::VehicleContact& c : contacts) {
    auto [it, fresh] = contacts_.try_emplace({c.a, c.b});
    Contact& k = it->second;
    if (fresh) {
      k.first = t;
      k.firstDepth = c.depth;
    }
    k.last = t;
    ++k.steps;
    if (!k.deepest.seen || c.depth > k.deepest.value) k.deepest = {c.depth, t, true};
  }
}

std::vector<Failure> RunObserver::failures(const CheckSpec& spec, std::size_t maxPerKind) const {
  std::vector<Failure> out;
  std::size_t kept = 0, dropped = 0;
  CheckKind current = CheckKind::kLimit;
  auto begin = [&](CheckKind kind) {
    current = kind;
    kept = dropped = 0;
  };
  auto add = [&](std::string vehicle, double t, std::string text) {
    if (kept >= maxPerKind) {
      ++dropped;
      return;
    }
    ++kept;
    out.push_back({current, std::move(vehicle), t, std::move(text)});
  };
  auto end = [&] {
    if (dropped > 0) out.push_back({current, "others", endTime_, std::to_string(dropped) + " more " + toString(current) + " failures not shown"});
  };

  // Limits: always (a breach is a defect of the library).
  begin(CheckKind::kLimit);
  for (const auto& [i, r] : breaches_)
    add(vehicleName(static_cast<int>(i)), r.t, r.text + "; out of limits " + std::to_string(r.count) + " times");
  end();

  // Contacts.
  if (spec.noContacts) {
    begin(CheckKind::kContact);
    for (const auto& [pair, c] : contacts_) {
      add(vehicleName(pair.first) + " and " + vehicleName(pair.second), c.first,
          "bodies overlap " + number(c.firstDepth) + " m deep (touching in " + std::to_string(c.steps) +
              " collision passes until t = " + number(c.last) + " s, deepest " + number(c.deepest.value) + " m at t = " +
              number(c.deepest.t) + " s)");
    }
    end();
  }

  // Formation time.
  if (spec.formationBy) {
    begin(CheckKind::kFormation);
    for (std::size_t i = 0; i < static_.size(); ++i) {
      const std::optional<double> at = formation_.acquiredAt(i);
      if (!at) {
        add(vehicleName(static_cast<int>(i)), endTime_,
            std::string("not static in its slot at the end of the run (mode ") + formations::toString(lastMode_[i]) +
                "), required from t = " + number(*spec.formationBy) + " s");
      } else if (*at > *spec.formationBy) {
        add(vehicleName(static_cast<int>(i)), *at,
            "static in its slot only from t = " + number(*at) + " s, required from t = " + number(*spec.formationBy) + " s");
      }
    }
    end();
  }

  // Error bounds.
  auto bound = [&](CheckKind kind, const std::optional<double>& limit, const std::vector<Extreme>& xs, const char* mode) {
    if (!limit) return;
    begin(kind);
    for (std::size_t i = 0; i < xs.size(); ++i) {
      const Extreme& x = xs[i];
      if (x.seen && !(x.value <= *limit))
        add(vehicleName(static_cast<int>(i)), x.t,
            std::string("err_pos ") + number(x.value) + " m while " + mode + ", above the bound " + number(*limit) + " m");
    }
    end();
  };
  bound(CheckKind::kStaticError, spec.maxStaticError, static_, "static");
  bound(CheckKind::kSwitchError, spec.maxSwitchError, switching_, "switching");
  return out;
}

}  // namespace formations::demo
