// events.csv: the team's events, one row each, under a temporary name until closed.
#include <formations/scenario/events_csv.h>

#include "csv_number.h"

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>

namespace formations::scenario {
namespace {

constexpr std::size_t kBufferBytes = std::size_t{1} << 16;  // flushed when this full

std::string ioError(const std::string& what, const std::filesystem::path& path) {
  return what + " " + path.string() + ": " + std::strerror(errno);
}

}  // namespace

EventWriter::EventWriter(std::filesystem::path path) : path_(std::move(path)) {
  tmp_ = path_;
  tmp_ += ".tmp";
  file_ = std::fopen(tmp_.c_str(), "wb");
  if (!file_) throw std::runtime_error(ioError("cannot open for writing", tmp_));
  buffer_ += kEventsHeader;
  buffer_ += '\n';
}

EventWriter::~EventWriter() {
  // Not closed: the run failed, and its rows must not replace an earlier run's file.
  if (!file_) return;
  std::fclose(file_);
  file_ = nullptr;
  std::error_code ec;
  std::filesystem::remove(tmp_, ec);
}

void EventWriter::write(const Team& team) {
  if (!file_) throw std::logic_error("EventWriter::write after close(): " + path_.string());
  if (team.stepCount() != step_) {
    previousStep_ = step_;
    previousD_ = d_;
    step_ = team.stepCount();
    d_ = team.leaderDistance();
  }
  using detail::appendNumber;
  std::string& b = buffer_;
  // step,t,d,kind,vehicle,a,b
  for (const Event& e : team.events()) {
    double d = d_;
    if (e.step == previousStep_) {
      d = previousD_;
    } else if (e.step != step_) {
      throw std::logic_error(path_.string() + ": an event of step " + std::to_string(e.step) + " drained at step " +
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
    if (b.size() >= kBufferBytes) flush();
  }
  dropped_ += team.droppedEvents();
}

void EventWriter::flush() {
  if (!buffer_.empty() && std::fwrite(buffer_.data(), 1, buffer_.size(), file_) != buffer_.size())
    throw std::runtime_error(ioError("cannot write", tmp_));
  buffer_.clear();
}

void EventWriter::close() {
  if (!file_) return;
  std::FILE* f = file_;
  try {
    flush();
  } catch (...) {
    file_ = nullptr;
    std::fclose(f);
    std::error_code ec;
    std::filesystem::remove(tmp_, ec);
    throw;
  }
  file_ = nullptr;
  std::error_code ec;
  if (std::fclose(f) != 0) {
    std::filesystem::remove(tmp_, ec);
    throw std::runtime_error(ioError("cannot close", tmp_));
  }
  std::filesystem::rename(tmp_, path_, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp_.string() + " to " + path_.string() + ": " + ec.message());
}

}  // namespace formations::scenario
