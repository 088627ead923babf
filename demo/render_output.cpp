#include "render_output.h"

#include <formations/render/error.h>
#include <formations/render/plots.h>
#include <formations/render/progress.h>
#include <formations/render/video.h>
#include <formations/scenario/telemetry.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <system_error>

namespace formations::demo {
namespace {

namespace fs = std::filesystem;
namespace fr = formations::render;
using Clock = std::chrono::steady_clock;

constexpr const char* kProgram = "formation_demo";
constexpr int kPlannedCurvePoints = 64;   // samples of a planned Hermite curve
constexpr std::size_t kMaxPathPoints = 4000;  // samples of the drawn leader path at most

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

void fail(RenderSettings& s, std::string message) {
  if (s.error.empty()) s.error = std::move(message);
}

// A whole decimal number in [lo, hi], or a message naming the flag.
std::optional<int> parseInt(const std::string& flag, const std::string& value, int lo, int hi, RenderSettings& s) {
  int v = 0;
  const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), v);
  if (ec != std::errc() || end != value.data() + value.size() || v < lo || v > hi) {
    fail(s, flag + ": '" + value + "' is not a whole number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return std::nullopt;
  }
  return v;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool contains(const std::string& s, const char* part) { return s.find(part) != std::string::npos; }

std::string formatFps(double fps) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", fps);
  return buffer;
}

}  // namespace

// ----------------------------------------------------------------------------- flags

const std::vector<RenderFlag>& renderFlags() {
  static const std::vector<RenderFlag> table = {
      {"--width", "N", "frame width, pixels (default 1280)",
       [](RenderSettings& s, const std::string& v) {
         if (auto n = parseInt("--width", v, kMinSize, kMaxSize, s)) s.width = *n;
       }},
      {"--height", "N", "frame height, pixels (default 720)",
       [](RenderSettings& s, const std::string& v) {
         if (auto n = parseInt("--height", v, kMinSize, kMaxSize, s)) s.height = *n;
       }},
      {"--fps", "F", "frames per simulated second, taken at times k/F (default 10; the simulation keeps its dt)",
       [](RenderSettings& s, const std::string& v) {
         char* end = nullptr;
         errno = 0;
         const double f = std::strtod(v.c_str(), &end);
         if (end != v.c_str() + v.size() || errno != 0 || !(f > 0.0) || f > kMaxFps) {
           fail(s, "--fps: '" + v + "' is not a frame rate in (0, " + formatFps(kMaxFps) + "] frames/s");
           return;
         }
         s.fps = f;
         s.fpsGiven = true;
       }},
      {"--every", "N", "instead of --fps: a frame every Nth simulation step",
       [](RenderSettings& s, const std::string& v) {
         if (auto n = parseInt("--every", v, 1, 1000000, s)) s.every = *n;
       }},
      {"--camera", "MODE",
       "follow, overview or fixed (top-down), follow-3d, overview-3d, fixed-3d, chase-3d (default follow)",
       [](RenderSettings& s, const std::string& v) {
         try {
           (void)fr::parseCameraSpec(v);
           s.camera = v;
         } catch (const fr::RenderError& e) {
           fail(s, e.what());
         }
       }},
      {"--gl", "API", "off-screen OpenGL: osmesa or egl (default osmesa)",
       [](RenderSettings& s, const std::string& v) {
         try {
           (void)fr::parseGlBackend(v);
           s.gl = v;
         } catch (const fr::RenderError& e) {
           fail(s, e.what());
         }
       }},
      {"--frames-only", nullptr, "write the PNG frames only, no plots and no video",
       [](RenderSettings& s, const std::string&) { s.framesOnly = true; }},
      {"--video", nullptr, "make DIR/run.mp4 with ffmpeg (the default when ffmpeg is installed)",
       [](RenderSettings& s, const std::string&) { s.video = true; }},
      {"--plots", nullptr, "make the error and path plots in DIR/plots with gnuplot (the default; also with --no-render)",
       [](RenderSettings& s, const std::string&) { s.plots = true; }},
  };
  return table;
}

std::optional<std::string> validate(const RenderSettings& s) {
  if (!s.error.empty()) return s.error;
  if (s.every > 0 && s.fpsGiven) return std::string("--every and --fps exclude each other (frames by step count or by simulated time)");
  if (s.framesOnly && s.video) return std::string("--frames-only and --video contradict each other (--frames-only makes no video)");
  if (s.framesOnly && s.plots) return std::string("--frames-only and --plots contradict each other (--frames-only makes no plots)");
  if (!s.enabled && s.video) return std::string("--video needs frames; it cannot go with --no-render");
  if (!s.enabled && s.framesOnly) return std::string("--frames-only needs frames; it cannot go with --no-render");
  return std::nullopt;
}

render::VehicleKind vehicleKind(const VehicleType& type) {
  const std::string mesh = lower(fs::path(type.mesh).stem().string()), name = lower(type.name);
  if (mesh == "car") return fr::VehicleKind::kCar;
  if (mesh == "aircraft") return fr::VehicleKind::kAircraft;
  for (const std::string& s : {mesh, name}) {
    if (contains(s, "aircraft") || contains(s, "plane") || contains(s, "jet") || contains(s, "uav") ||
        contains(s, "drone"))
      return fr::VehicleKind::kAircraft;
    if (contains(s, "car") || contains(s, "truck") || contains(s, "rover")) return fr::VehicleKind::kCar;
  }
  return fr::VehicleKind::kCar;
}

std::string formationHudLine(double formationTime) {
  char line[64];
  std::snprintf(line, sizeof line, "in formation at t = %.2f s", formationTime);
  return line;
}

// ----------------------------------------------------------------------------- the output

RenderOutput::RenderOutput(const RenderSettings& settings, const fs::path& out, const scenario::Scenario& scenario,
                           const bullet::FormationAction& action, const fs::path& assetsDir,
                           std::function<bool()> interrupted)
    : settings_(settings), out_(out), scenario_(scenario), action_(action), interrupted_(std::move(interrupted)) {
  frames_ = settings.enabled;
  plots_ = settings.plots || (settings.enabled && !settings.framesOnly);
  video_ = frames_ && (settings.video || !settings.framesOnly);
  if (!frames_) return;

  const Team& team = action.team();
  const std::int64_t steps = scenario.steps();
  if (settings.every > 0) {
    totalFrames_ = (steps + settings.every - 1) / settings.every;
    outputFps_ = 1.0 / (settings.every * scenario.dt);
  } else {
    // Frames at t_k = k/fps for every t_k before the end of the run: ceil(duration·fps).
    totalFrames_ = static_cast<std::int64_t>(std::ceil(static_cast<double>(steps) * scenario.dt * settings.fps - 1e-6));
    outputFps_ = settings.fps;
  }
  totalFrames_ = std::max<std::int64_t>(1, totalFrames_);

  // Frames and a video of an earlier run in this folder would mix with the new ones.
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(out / "frames", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.size() == 16 && name.rfind("frame_", 0) == 0 && entry.path().extension() == ".png") fs::remove(entry.path(), ec);
  }
  fs::remove(out / "run.mp4", ec);

  for (const VehicleType& type : team.vehicleTypes()) kinds_.push_back(vehicleKind(type));
  trails_.resize(1 + team.followers().size());
  fr::RendererOptions ro;
  ro.width = settings.width;
  ro.height = settings.height;
  ro.gl = fr::parseGlBackend(settings.gl);
  // The scenario's assets folder when it has meshes, else the renderer's own search.
  if (fs::exists(assetsDir / "meshes" / "aircraft.obj", ec) && fs::exists(assetsDir / "meshes" / "car.obj", ec))
    ro.meshDir = (assetsDir / "meshes").string();
  try {
    renderer_ = std::make_unique<fr::Renderer>(ro);
  } catch (const fr::RenderError& e) {
    throw fr::RenderError(std::string("cannot render: ") + e.what() + " (--gl " +
                          (ro.gl == fr::GlBackend::kOsMesa ? "egl" : "osmesa") +
                          " tries the other backend; --no-render runs without frames)");
  }
  camera_.emplace(cameraOptions());
  fr::PngSequenceWriterOptions wo;
  wo.dir = out.string();
  writer_ = std::make_unique<fr::PngSequenceWriter>(wo);

  std::fprintf(stderr, "%s: rendering %lld frames %dx%d at %s fps (camera %s, %s) to %s\n", kProgram,
               static_cast<long long>(totalFrames_), settings.width, settings.height, formatFps(outputFps_).c_str(),
               settings.camera.c_str(), renderer_->glDescription().c_str(), writer_->framesDir().c_str());
}

RenderOutput::~RenderOutput() = default;

std::int64_t RenderOutput::frameStep(std::int64_t frame) const {
  if (settings_.every > 0) return frame * settings_.every;
  // The first step at or after t_k = k/fps (up to rounding of dt).
  const double step = static_cast<double>(frame) / (settings_.fps * scenario_.dt);
  return std::max<std::int64_t>(0, static_cast<std::int64_t>(std::ceil(step - 1e-6)));
}

fr::CameraOptions RenderOutput::cameraOptions() const {
  fr::CameraOptions options = fr::parseCameraSpec(settings_.camera);
  if (options.mode != fr::CameraMode::kFixed) return options;

  // A fixed camera sees the whole run: drive a second team (pure core, no Bullet) through the
  // scenario for its extent, and let an overview camera frame that box once.
  Team dry(scenario_.freshTeamSpec());
  double minX = dry.leaderPose().x, maxX = minX, minY = dry.leaderPose().y, maxY = minY, size = 0.0;
  for (const VehicleType& type : dry.vehicleTypes()) size = std::max({size, type.length, type.width});
  auto add = [&](const Team& team) {
    auto grow = [&](double x, double y) {
      if (!std::isfinite(x) || !std::isfinite(y)) return;
      minX = std::min(minX, x);
      maxX = std::max(maxX, x);
      minY = std::min(minY, y);
      maxY = std::max(maxY, y);
    };
    grow(team.leaderPose().x, team.leaderPose().y);
    for (const FollowerState& f : team.followers()) grow(f.pose.x, f.pose.y);
  };
  add(dry);
  // Long runs take seconds here: a progress line after the first second, and a signal stops
  // the pass (the demo then ends before its first step).
  const auto start = Clock::now();
  auto last = start;
  bool shown = false;
  const std::int64_t steps = scenario_.steps();
  for (std::int64_t k = 0; k < steps; ++k) {
    dry.step(scenario_.dt);
    add(dry);
    if ((k & 1023) != 1023) continue;
    if (interrupted_ && interrupted_()) break;
    const auto now = Clock::now();
    if (seconds(now - start) >= 1.0 && seconds(now - last) >= 0.2) {
      last = now;
      shown = true;
      std::fprintf(stderr, "\r%s: fixed camera: pre-pass step %lld/%lld  %5.1f%%   ", kProgram, static_cast<long long>(k + 1),
                   static_cast<long long>(steps), 100.0 * static_cast<double>(k + 1) / static_cast<double>(steps));
      std::fflush(stderr);
    }
  }
  if (shown) std::fputc('\n', stderr);
  fr::CameraOptions probeOptions = options;
  probeOptions.mode = fr::CameraMode::kOverview;
  fr::Camera probe(probeOptions);
  fr::SceneSnapshot corners;
  for (const auto& [x, y] : {std::pair{minX, minY}, std::pair{minX, maxY}, std::pair{maxX, minY}, std::pair{maxX, maxY}}) {
    fr::VehicleDraw v;
    v.x = x;
    v.y = y;
    v.length = v.width = size;
    corners.vehicles.push_back(v);
  }
  options.fixed = probe.update(corners, 0.0, static_cast<double>(settings_.width) / settings_.height);
  return options;
}

void RenderOutput::recordTrails() {
  const Team& team = action_.team();
  const double t = team.time();
  auto record = [&](Trail& trail, const geometry::Pose2& pose, const VehicleType& type) {
    // A point per fraction of a body length: smooth curves, few points on straight runs.
    const double spacing = std::max(0.25, 0.05 * type.length);
    if (!std::isfinite(pose.x) || !std::isfinite(pose.y)) return;
    if (trail.points.empty() || std::hypot(pose.x - trail.points.back().x, pose.y - trail.points.back().y) >= spacing) {
      trail.points.push_back({pose.x, pose.y});
      trail.t.push_back(t);
    }
    while (!trail.t.empty() && (trail.t.front() < t - kTrailSeconds || trail.points.size() > kTrailMaxPoints)) {
      trail.t.pop_front();
      trail.points.pop_front();
    }
  };
  record(trails_[0], team.leaderPose(), team.vehicleTypes()[static_cast<std::size_t>(team.leaderType())]);
  for (std::size_t i = 0; i < team.followers().size(); ++i) {
    const FollowerState& f = team.followers()[i];
    record(trails_[i + 1], f.pose, team.vehicleTypes()[static_cast<std::size_t>(f.type)]);
  }
}

void RenderOutput::buildScene() {
  const Team& team = action_.team();
  const auto& types = team.vehicleTypes();
  const auto& followers = team.followers();
  fr::SceneSnapshot& s = scene_;
  s.time = team.time();
  s.title = scenario_.name;

  // Vehicles: the leader first, then the followers in their colours; contacts highlighted.
  std::vector<bool> touching(1 + followers.size(), false);
  for (const bullet::VehicleContact& c : action_.contacts()) {
    for (bullet::VehicleId id : {c.a, c.b}) {
      const std::size_t k = static_cast<std::size_t>(id + 1);
      if (k < touching.size()) touching[k] = true;
    }
  }
  s.contacts = static_cast<int>(std::count(touching.begin(), touching.end(), true));
  s.vehicles.clear();
  auto vehicle = [&](const geometry::Pose2& pose, int type, fr::Rgb colour, bool leader, bool contact, std::string label) {
    fr::VehicleDraw v;
    v.x = pose.x;
    v.y = pose.y;
    v.theta = pose.theta;
    v.kind = kinds_[static_cast<std::size_t>(type)];
    v.colour = colour;
    v.leader = leader;
    v.inContact = contact;
    v.length = types[static_cast<std::size_t>(type)].length;
    v.width = types[static_cast<std::size_t>(type)].width;
    v.label = std::move(label);
    s.vehicles.push_back(std::move(v));
  };
  vehicle(team.leaderPose(), team.leaderType(), fr::leaderColour(), true, touching[0], "L");
  for (std::size_t i = 0; i < followers.size(); ++i)
    vehicle(followers[i].pose, followers[i].type, fr::followerColour(i), false, touching[i + 1], "f" + std::to_string(i));

  // Trails: the recorded points, ending at the vehicle's position now.
  s.trails.resize(trails_.size());
  for (std::size_t k = 0; k < trails_.size(); ++k) {
    fr::Polyline& line = s.trails[k];
    line.colour = k == 0 ? fr::leaderColour() : fr::followerColour(k - 1);
    line.points.assign(trails_[k].points.begin(), trails_[k].points.end());
    const fr::VehicleDraw& v = s.vehicles[k];
    if (line.points.empty() || line.points.back().x != v.x || line.points.back().y != v.y) line.points.push_back({v.x, v.y});
  }

  // The leader's retained path, sampled about every metre (exact arcs in between).
  const geometry::LeaderPath& path = team.path();
  s.leaderPath.colour = fr::leaderColour();
  s.leaderPath.points.clear();
  const double begin = path.beginS(), end = path.endS();
  if (end > begin) {
    const double h = std::max(1.0, (end - begin) / static_cast<double>(kMaxPathPoints));
    for (double at = begin; at < end; at += h) {
      const geometry::Pose2 p = path.poseAt(at);
      s.leaderPath.points.push_back({p.x, p.y});
    }
    s.leaderPath.points.push_back({path.endPose().x, path.endPose().y});
  }

  // Slot ghosts where each follower's slot of the current (target) formation is now, and the
  // planned Hermite curves of acquiring followers.
  const int current = team.currentFormation();
  const int target = team.switchTarget() >= 0 ? team.switchTarget() : current;
  const Formation& formation = team.formations()[static_cast<std::size_t>(target)];
  const double d = team.leaderDistance();
  s.slots.clear();
  s.plannedCurves.clear();
  double maxError = std::numeric_limits<double>::quiet_NaN();
  int switching = 0, acquiring = 0;
  for (std::size_t i = 0; i < followers.size(); ++i) {
    const FollowerState& f = followers[i];
    const VehicleType& type = types[static_cast<std::size_t>(f.type)];
    if (f.slot >= 0 && static_cast<std::size_t>(f.slot) < formation.slots.size()) {
      const Slot& slot = formation.slots[static_cast<std::size_t>(f.slot)];
      const geometry::Pose2 at = team.slotPose(d + slot.p, slot.q);
      fr::SlotGhost ghost;
      ghost.x = at.x;
      ghost.y = at.y;
      ghost.theta = at.theta;
      ghost.colour = fr::followerColour(i);
      ghost.length = type.length;
      ghost.width = type.width;
      ghost.kind = kinds_[static_cast<std::size_t>(f.type)];
      s.slots.push_back(ghost);
    }
    if (const control::AcquisitionPlan* plan = team.acquisition(i)) {
      // The part still ahead: τ = (d − d0)/Δd now (the part behind is the trail).
      const double tau0 = plan->length > 0.0 ? std::clamp((d - plan->d0) / plan->length, 0.0, 1.0) : 0.0;
      fr::Polyline curve;
      curve.colour = fr::followerColour(i);
      for (int k = 0; k <= kPlannedCurvePoints; ++k) {
        const double tau = tau0 + (1.0 - tau0) * static_cast<double>(k) / kPlannedCurvePoints;
        const Eigen::Vector2d p = plan->curve.point(tau);
        curve.points.push_back({p.x(), p.y()});
      }
      s.plannedCurves.push_back(std::move(curve));
    }
    const double e = scenario::groundTruth(team, i).errPos;
    if (std::isfinite(e) && !(e <= maxError)) maxError = e;
    switching += f.mode == FollowerMode::kSwitching;
    acquiring += f.mode == FollowerMode::kAcquiring;
  }
  s.maxError = maxError;

  // HUD: the formation, "from → to" while a switch runs; the leader's controls; who is busy.
  s.formation = formation.name;
  if (target != current)
    s.formation = team.formations()[static_cast<std::size_t>(current)].name + " \u2192 " + formation.name;
  s.hudLines.clear();
  char line[128];
  std::snprintf(line, sizeof line, "leader %.1f m/s, K %+.4f 1/m", team.leaderControls().u, team.leaderControls().K);
  s.hudLines.emplace_back(line);
  if (switching + acquiring > 0) {
    std::string busy;
    if (switching > 0) busy += std::to_string(switching) + " switching";
    if (acquiring > 0) busy += (busy.empty() ? "" : ", ") + std::to_string(acquiring) + " acquiring";
    s.hudLines.push_back(busy);
  }
  // Every follower static now: since when (summary.json's formation_time if it stays so).
  if (!followers.empty())
    if (const std::optional<double> formed = formation_.formationTime()) s.hudLines.push_back(formationHudLine(*formed));
}

void RenderOutput::observe() {
  if (frames_ || plots_) formation_.observe(action_.team());
  if (!frames_) return;
  const Team& team = action_.team();
  recordTrails();

  const std::int64_t step = team.stepCount();
  bool built = false;
  // More than one frame falls on a step when the step is longer than 1/fps.
  while (framesDone_ < totalFrames_ && frameStep(framesDone_) <= step) {
    if (framesDone_ == 0) start_ = Clock::now();
    if (!built) buildScene();
    built = true;
    const fr::CameraView& view =
        camera_->update(scene_, 1.0 / outputFps_, static_cast<double>(settings_.width) / settings_.height);
    fr::Image image = writer_->recycledImage();
    const auto t0 = Clock::now();
    renderer_->render(scene_, view, image);
    renderSeconds_ += seconds(Clock::now() - t0);
    writer_->submit(std::move(image));
    ++framesDone_;
  }
}

std::string RenderOutput::progressText() const {
  if (!frames_ || framesDone_ == 0) return "";
  return fr::formatProgress(framesDone_, totalFrames_, seconds(Clock::now() - start_));
}

void RenderOutput::finish(bool interrupted) {
  if (finished_) return;
  finished_ = true;
  if (frames_) {
    writer_->finish();
    wallSeconds_ = framesDone_ > 0 ? seconds(Clock::now() - start_) : 0.0;
    const fr::PngSequenceStats st = writer_->stats();
    const double n = static_cast<double>(std::max<std::int64_t>(1, st.frames));
    std::fprintf(stderr,
                 "%s: %lld frames in %.2f s wall (%.1f frames/s): render %.1f ms/frame, PNG %.1f ms/frame on the "
                 "writer threads, %.1f MiB\n",
                 kProgram, static_cast<long long>(st.frames), wallSeconds_,
                 wallSeconds_ > 0.0 ? static_cast<double>(st.frames) / wallSeconds_ : 0.0, 1e3 * renderSeconds_ / n,
                 1e3 * st.encodeSeconds / n, static_cast<double>(st.bytes) / (1024.0 * 1024.0));
  }
  if (interrupted) {
    if (plots_ || video_) std::fprintf(stderr, "%s: interrupted: no plots or video made\n", kProgram);
    return;
  }
  auto report = [&](const fr::ToolResult& r, const char* what, double wall) {
    if (r.ok()) {
      std::fprintf(stderr, "%s: %s made in %.2f s\n", kProgram, what, wall);
    } else {
      std::fprintf(stderr, "%s: %s\n", kProgram, r.message.c_str());
      if (r.status != fr::ToolStatus::kToolMissing) ok_ = false;
    }
  };
  if (plots_) {
    fr::PlotOptions po;
    po.csvPath = (out_ / "telemetry.csv").string();
    po.outDir = (out_ / "plots").string();
    po.title = scenario_.name;
    if (const std::optional<double> formed = formation_.formationTime(); formed && formation_.followers() > 0)
      po.markTime = *formed;
    const auto t0 = Clock::now();
    const fr::ToolResult r = fr::makePlots(po);
    report(r, "plots", seconds(Clock::now() - t0));
    if (r.ok()) plotFiles_ = r.outputs;
  }
  if (video_ && framesDone_ > 0 && !(interrupted_ && interrupted_())) {
    fr::VideoOptions vo;
    vo.dir = out_.string();
    vo.fps = outputFps_;
    const auto t0 = Clock::now();
    const fr::ToolResult r = fr::makeVideo(vo);
    report(r, "video", seconds(Clock::now() - t0));
    if (r.ok() && !r.outputs.empty()) videoFile_ = r.outputs.front();
  }
}

void RenderOutput::printOutputs(const fs::path& shownFolder) const {
  auto shown = [&](const std::string& path) {
    if (shownFolder.empty()) return path;
    const fs::path rel = fs::path(path).lexically_relative(out_);
    return rel.empty() || *rel.begin() == ".." ? path : (shownFolder / rel).string();
  };
  if (frames_ && framesDone_ > 0) {
    const std::string last = fs::path(writer_->framePath(framesDone_ - 1)).filename().string();
    std::printf("%s: frames: %s … %s (%lld frames, %dx%d, %s fps)\n", kProgram, shown(writer_->framePath(0)).c_str(), last.c_str(),
                static_cast<long long>(framesDone_), settings_.width, settings_.height, formatFps(outputFps_).c_str());
  }
  if (!plotFiles_.empty()) {
    std::string list;
    for (const std::string& p : plotFiles_) list += (list.empty() ? "" : ", ") + shown(p);
    std::printf("%s: plots: %s\n", kProgram, list.c_str());
  }
  if (!videoFile_.empty()) std::printf("%s: video: %s\n", kProgram, shown(videoFile_).c_str());
}

}  // namespace formations::demo
