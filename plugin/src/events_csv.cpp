// events.csv: the team's events, one row each, under a temporary name until closed.
#include <formations/scenario/events_csv.h>

#include "csv_number.h"

#include <stdexcept>

namespace formations::scenario {
namespace {

constexpr std::size_t kBufferBytes = std::size_t{1} << 16;  // flushed when this full

}  // namespace

EventWriter::EventWriter(std::filesystem::path path) : file_(std::move(path), kBufferBytes) {
  file_.buffer() += kEventsHeader;
  file_.buffer() += '\n';
}

void EventWriter::write(const Team& team) {
  if (!file_.isOpen()) throw std::logic_error("EventWriter::write after close(): " + path().string());
  if (team.stepCount() != step_) {
    previousStep_ = step_;
    previousD_ = d_;
    step_ = team.stepCount();
    d_ = team.leaderDistance();
  }
  using detail::appendNumber;
  std::string& b = file_.buffer();
  // step,t,d,kind,vehicle,a,b
  for (const Event& e : team.events()) {
    double d = d_;
    if (e.step == previousStep_) {
      d = previousD_;
    } else if (e.step != step_) {
      throw std::logic_error(path().string() + ": an event of step " + std::to_string(e.step) + " drained at step " +
                             std::to_string(step_) + ": EventWriter::write must see every step's state");
    }
    appendNumber(b, e.step);
    b += ',';
    appendNumber(b, e.t);
    b += ',';
    appendNumber(b, d);
    b += ',';
    b += toString(e.kind);
    b += ',';
    if (e.follower >= 0) {
      b += 'f';
      appendNumber(b, static_cast<std::int64_t>(e.follower));
    } else {
      b += "leader";
    }
    b += ',';
    appendNumber(b, e.value[0]);
    b += ',';
    appendNumber(b, e.value[1]);
    b += '\n';
    ++rows_;
    file_.flushIfFull();
  }
  dropped_ += team.droppedEvents();
}

void EventWriter::close() { file_.close(); }

}  // namespace formations::scenario
