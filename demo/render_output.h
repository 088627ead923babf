#pragma once
/// @file
/// formation_demo's frames, plots and video: the render flags, and an observer that fills a
/// render::SceneSnapshot from the team after every step, renders a frame at each simulated time
/// k/fps (or every Nth step) into DIR/frames/frame_%06d.png, and at the end makes the plots
/// (gnuplot) and DIR/run.mp4 (ffmpeg). Everything the user reads is printed here or by the demo.
#include <formations/bullet/formation_action.h>
#include <formations/render/camera.h>
#include <formations/render/gl_context.h>
#include <formations/render/png_sequence_writer.h>
#include <formations/render/renderer.h>
#include <formations/render/scene.h>
#include <formations/scenario/scenario.h>
#include <formations/scenario/telemetry.h>

#include <chrono>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace formations::demo {

/// Default frame width, pixels.
inline constexpr int kDefaultWidth = 1280;
/// Default frame height, pixels.
inline constexpr int kDefaultHeight = 720;
/// Default output frame rate, frames per simulated second (the default run: 200 frames).
inline constexpr double kDefaultFps = 10.0;
/// Smallest accepted --width / --height, pixels.
inline constexpr int kMinSize = 16;
/// Largest accepted --width / --height, pixels.
inline constexpr int kMaxSize = 8192;
/// Largest accepted --fps, frames per simulated second.
inline constexpr double kMaxFps = 240.0;
/// Simulated seconds of past positions kept (and drawn) per vehicle trail, s.
inline constexpr double kTrailSeconds = 12.0;
/// Most points kept per trail (older ones are dropped first).
inline constexpr std::size_t kTrailMaxPoints = 2048;

/// What the render flags of formation_demo asked for.
struct RenderSettings {
  bool enabled = true;            ///< frames are rendered (false with --no-render)
  int width = kDefaultWidth;      ///< --width, pixels
  int height = kDefaultHeight;    ///< --height, pixels
  double fps = kDefaultFps;       ///< --fps: frames per simulated second, taken at times k/fps
  bool fpsGiven = false;          ///< --fps was on the command line
  int every = 0;                  ///< --every N: a frame every Nth step instead (0: by fps)
  std::string camera = "follow";  ///< --camera, as for render::parseCameraSpec
  std::string gl = "osmesa";      ///< --gl, as for render::parseGlBackend
  bool framesOnly = false;        ///< --frames-only: neither plots nor video
  bool video = false;             ///< --video was given (the default makes one when ffmpeg exists)
  bool plots = false;             ///< --plots was given (also works with --no-render)
  std::string error;              ///< the first bad value met while parsing, "" if none
};

/// One render flag of formation_demo's command line.
struct RenderFlag {
  const char* name;   ///< "--width"
  const char* value;  ///< name of the value in the help text, or nullptr for a switch
  const char* help;   ///< help text
  /// Records the value, or a message naming the flag and the valid values in settings.error.
  void (*apply)(RenderSettings& settings, const std::string& value);
};

/// The render flags, in help order (--no-render stays in the demo's own table).
const std::vector<RenderFlag>& renderFlags();

/// The first problem of `settings` (a bad value, or flags that contradict each other), as a
/// message that names the flag and what would be valid; std::nullopt when they are usable.
std::optional<std::string> validate(const RenderSettings& settings);

/// The HUD line of a team whose every follower is static since `formationTime` (s):
/// "in formation at t = 6.25 s".
std::string formationHudLine(double formationTime);

/// Which mesh draws vehicles of `type`: from the mesh file's name ("car.obj", "aircraft.obj"),
/// else from the type's name; a car when neither says.
render::VehicleKind vehicleKind(const VehicleType& type);

/// Renders the frames of one run, then makes the plots and the video. Construct it after the
/// FormationAction, call observe() once before the first step and after every step, finish()
/// after the telemetry is closed, and printOutputs() last. With --no-render and no --plots it
/// does nothing at all.
class RenderOutput {
 public:
  /// Sets up the renderer (GL context, meshes, font), the camera and the PNG writer for run
  /// folder `out`; removes frames and the video a previous run left there. Throws
  /// render::RenderError naming the backend, file or folder that failed. `interrupted`, when
  /// given, is asked during the fixed camera's pre-pass over the run (which then stops early).
  RenderOutput(const RenderSettings& settings, const std::filesystem::path& out,
               const scenario::Scenario& scenario, const bullet::FormationAction& action,
               const std::filesystem::path& assetsDir, std::function<bool()> interrupted = {});
  ~RenderOutput();
  RenderOutput(const RenderOutput&) = delete;
  RenderOutput& operator=(const RenderOutput&) = delete;

  /// Records the vehicles' trails and renders every frame due at the team's current step.
  /// Rethrows (as render::RenderError) a failure to write a frame.
  void observe();
  /// The progress of the frames, "frame 120/200 (60%)  11.2 fps  ETA 0:07"; "" without frames.
  std::string progressText() const;
  /// Waits until every frame is on disk, then (unless `interrupted`) makes the plots and the
  /// video as asked; prints the tools' messages on stderr. Rethrows a frame write failure. No
  /// video is started once the constructor's `interrupted` says so.
  void finish(bool interrupted);
  /// Prints on stdout where the frames, plots and video are, under `shownFolder` in place of
  /// the folder they were written to (the demo's run folder once it commits), if given.
  void printOutputs(const std::filesystem::path& shownFolder = {}) const;
  /// The video made, or "" (none, or ffmpeg failed).
  const std::string& videoFile() const { return videoFile_; }
  /// False when gnuplot or ffmpeg ran and failed (a missing tool is not a failure).
  bool ok() const { return ok_; }
  /// Frames rendered so far.
  std::int64_t frames() const { return framesDone_; }

 private:
  struct Trail {
    std::deque<double> t;               // simulated time of each point, s
    std::deque<render::Point2> points;  // m, world frame, oldest first
  };
  std::int64_t frameStep(std::int64_t frame) const;
  void recordTrails();
  void buildScene();
  render::CameraOptions cameraOptions() const;

  RenderSettings settings_;
  std::filesystem::path out_;
  const scenario::Scenario& scenario_;
  const bullet::FormationAction& action_;
  std::function<bool()> interrupted_;
  bool frames_ = false, plots_ = false, video_ = false;  // what this run makes
  double outputFps_ = 0.0;            // frame rate of the video, frames/s
  std::int64_t totalFrames_ = 0, framesDone_ = 0;
  std::unique_ptr<render::Renderer> renderer_;
  std::optional<render::Camera> camera_;
  std::unique_ptr<render::PngSequenceWriter> writer_;
  render::SceneSnapshot scene_;
  std::vector<Trail> trails_;         // leader first, then followers
  std::vector<render::VehicleKind> kinds_;  // per vehicle type
  scenario::FormationTime formation_; // for the HUD's "in formation at t = …" and the plots' mark
  std::chrono::steady_clock::time_point start_;
  double renderSeconds_ = 0.0;        // wall time inside Renderer::render, s
  double wallSeconds_ = 0.0;          // first frame to last frame on disk, s
  bool finished_ = false, ok_ = true;
  std::vector<std::string> plotFiles_;
  std::string videoFile_;
};

}  // namespace formations::demo
