#include "telemetry_output.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <stdexcept>
#include <system_error>

namespace formations::demo {
namespace {

constexpr const char* kEveryFlag = "--telemetry-every";
constexpr const char* kVehiclesFlag = "--telemetry-vehicles";
constexpr std::size_t kBufferBytes = std::size_t{1} << 20;  // flushed when this full
constexpr std::size_t kMaxRowBytes = 512;                  // 15 fields, each well under 32 bytes

// Digits only (no sign, no space) into `out`; false if empty, not all digits or too large.
bool parseDigits(const std::string& s, std::size_t begin, std::uint64_t& out) {
  if (begin >= s.size()) return false;
  const char* first = s.data() + begin;
  const char* last = s.data() + s.size();
  if (!std::all_of(first, last, [](char c) { return c >= '0' && c <= '9'; })) return false;
  const auto r = std::from_chars(first, last, out);
  return r.ec == std::errc() && r.ptr == last;
}

void applyEvery(TelemetrySettings& s, const std::string& v) {
  std::uint64_t n = 0;
  if (!parseDigits(v, 0, n) || n < 1 || n > static_cast<std::uint64_t>(kMaxTelemetryEvery)) {
    if (s.error.empty())
      s.error = std::string(kEveryFlag) + ": must be a whole number of steps from 1 to " +
                std::to_string(kMaxTelemetryEvery) + ", got '" + v + "'";
    return;
  }
  s.every = static_cast<std::int64_t>(n);
}

void applyVehicles(TelemetrySettings& s, const std::string& v) {
  auto fail = [&](const std::string& why) {
    if (s.error.empty())
      s.error = std::string(kVehiclesFlag) + ": " + why +
                " (valid: all, or a comma-separated list of the ids of telemetry.csv: leader, f0, f1, ...)";
  };
  VehicleSelection sel;
  if (v == "all") {
    s.vehicles = sel;
    return;
  }
  sel.all = false;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = v.find(',', start);
    const std::string item = v.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    std::uint64_t index = 0;
    if (item.empty()) return fail("empty entry in '" + v + "'");
    if (item == "all") return fail("'all' cannot be combined with other ids in '" + v + "'");
    if (item == "leader") {
      if (sel.leader) return fail("'leader' is listed twice");
      sel.leader = true;
    } else if (item[0] == 'f' && parseDigits(item, 1, index) && (item.size() == 2 || item[1] != '0')) {
      const auto f = static_cast<std::size_t>(index);
      if (std::find(sel.followers.begin(), sel.followers.end(), f) != sel.followers.end())
        return fail("'" + item + "' is listed twice");
      sel.followers.push_back(f);
    } else {
      return fail("'" + item + "' is not a vehicle id");
    }
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  std::sort(sel.followers.begin(), sel.followers.end());
  s.vehicles = std::move(sel);
}

std::string ioError(const std::string& what, const std::filesystem::path& path) {
  return what + " " + path.string() + ": " + std::strerror(errno);
}

// The same number formatting as scenario::TelemetryWriter: std::to_chars' shortest round-trip form.
void appendNumber(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}
void appendNumber(std::string& out, std::int64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

}  // namespace

const std::vector<TelemetryFlag>& telemetryFlags() {
  static const std::vector<TelemetryFlag> table = {
      {kEveryFlag, "N", "telemetry rows of every Nth step only (step 0 and the last step always; default 1)", applyEvery},
      {kVehiclesFlag, "LIST",
       "telemetry rows of these vehicles only: all (default) or ids as in telemetry.csv, e.g. leader,f0,f3", applyVehicles},
  };
  return table;
}

std::optional<std::string> validate(const TelemetrySettings& settings) {
  if (!settings.error.empty()) return settings.error;
  return std::nullopt;
}

std::optional<std::string> checkSelection(const VehicleSelection& selection, std::size_t followers) {
  if (selection.all || selection.followers.empty() || selection.followers.back() < followers) return std::nullopt;
  const std::string have = followers == 0 ? "it has no followers" : "its followers are f0.." + ("f" + std::to_string(followers - 1));
  return std::string(kVehiclesFlag) + ": f" + std::to_string(selection.followers.back()) + " is not in this scenario: " + have;
}

// ----------------------------------------------------------------------------- SelectedTelemetryWriter

SelectedTelemetryWriter::SelectedTelemetryWriter(std::filesystem::path path, VehicleSelection selection)
    : path_(std::move(path)), selection_(std::move(selection)) {
  tmp_ = path_;
  tmp_ += ".tmp";
  file_ = std::fopen(tmp_.c_str(), "wb");
  if (!file_) throw std::runtime_error(ioError("cannot open for writing", tmp_));
  buffer_.reserve(kBufferBytes + kMaxRowBytes);
  buffer_ += scenario::kTelemetryHeader;
  buffer_ += '\n';
}

SelectedTelemetryWriter::~SelectedTelemetryWriter() {
  try {
    close();
  } catch (...) {
    // A destructor cannot report; callers that care call close() themselves.
  }
}

void SelectedTelemetryWriter::write(const Team& team) {
  if (!file_) throw std::logic_error("SelectedTelemetryWriter::write after close(): " + path_.string());
  const std::int64_t step = team.stepCount();
  const double t = team.time(), d = team.leaderDistance();
  std::string& b = buffer_;
  // step,t,id,role,mode,x,y,theta,u,K,d,p,q,err_pos,err_theta
  if (selection_.all || selection_.leader) {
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
  const std::size_t n = selection_.all ? followers.size() : selection_.followers.size();
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = selection_.all ? k : selection_.followers[k];
    if (i >= followers.size()) break;  // checkSelection rejects these before the run
    const FollowerState& f = followers[i];
    const scenario::GroundTruth g = scenario::groundTruth(team, i);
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
    if (b.size() >= kBufferBytes) flush();
  }
  if (b.size() >= kBufferBytes) flush();
}

void SelectedTelemetryWriter::flush() {
  if (!buffer_.empty() && std::fwrite(buffer_.data(), 1, buffer_.size(), file_) != buffer_.size())
    throw std::runtime_error(ioError("cannot write", tmp_));
  buffer_.clear();
}

void SelectedTelemetryWriter::close() {
  if (!file_) return;
  std::FILE* f = file_;
  try {
    flush();
  } catch (...) {
    file_ = nullptr;
    std::fclose(f);
    throw;
  }
  file_ = nullptr;
  if (std::fclose(f) != 0) throw std::runtime_error(ioError("cannot close", tmp_));
  std::error_code ec;
  std::filesystem::rename(tmp_, path_, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp_.string() + " to " + path_.string() + ": " + ec.message());
}

// ----------------------------------------------------------------------------- Telemetry

Telemetry::Telemetry(const std::filesystem::path& path, const TelemetrySettings& settings, std::int64_t lastStep)
    : settings_(settings), lastStep_(lastStep) {
  // Every vehicle: the library's own writer, so the default output is exactly what it writes.
  if (settings_.vehicles.all)
    all_.emplace(path);
  else
    selected_.emplace(path, settings_.vehicles);
}

void Telemetry::writeNow(const Team& team) {
  if (all_)
    all_->write(team);
  else
    selected_->write(team);
  lastWritten_ = team.stepCount();
}

void Telemetry::write(const Team& team) {
  if (telemetryStep(team.stepCount(), settings_.every, lastStep_)) writeNow(team);
}

void Telemetry::finish(const Team& team) {
  if (team.stepCount() != lastWritten_) writeNow(team);
  if (all_)
    all_->close();
  else
    selected_->close();
}

std::int64_t Telemetry::rows() const noexcept { return all_ ? all_->rows() : selected_->rows(); }

}  // namespace formations::demo
