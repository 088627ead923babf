// Frames per second at 1280×720 with 50 vehicles: render only, PNG encode only, and the whole
// pipeline (render on this thread, encode on the writer's threads). Not run by ctest:
//   build/tests/render/formations_render_bench [--benchmark_format=json]
// Every benchmark reports frames/s as the "fps" counter (wall-clock time) and the CPU time of
// the whole process per frame (all threads: llvmpipe's and the encoders') as "cpu_ms/frame",
// which does not depend on what else the machine is running.
#include <formations/render/camera.h>
#include <formations/render/png_sequence_writer.h>
#include <formations/render/renderer.h>

#include "test_scene.h"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <ctime>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

namespace {

using namespace formations::render;

constexpr int kWidth = 1280, kHeight = 720, kVehicles = 50;
constexpr double kFrameDt = 1.0 / 30.0;

std::string scratchDir(const char* name) {
  const auto dir = std::filesystem::temp_directory_path() / (std::string("formations_render_bench_") + name);
  std::filesystem::remove_all(dir);
  return dir.string();
}

Renderer& renderer() {
  static Renderer r([] {
    RendererOptions o;
    o.width = kWidth;
    o.height = kHeight;
    return o;
  }());
  return r;
}

// One frame of the moving scene: the camera follows, the team drives on.
struct Movie {
  Camera camera{CameraOptions{}};
  int frame = 0;
  SceneSnapshot next() {
    SceneSnapshot scene = test::makeScene(kVehicles - 1, 12.0 + frame * kFrameDt);
    camera.update(scene, frame == 0 ? 0.0 : kFrameDt, static_cast<double>(kWidth) / kHeight);
    ++frame;
    return scene;
  }
};

const Image& sampleFrame() {
  static const Image image = [] {
    Movie movie;
    const SceneSnapshot scene = movie.next();
    return renderer().render(scene, movie.camera.view());
  }();
  return image;
}

double processCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Wall and process CPU time from construction to report().
struct Meter {
  std::chrono::steady_clock::time_point wall = std::chrono::steady_clock::now();
  double cpu = processCpuSeconds();
  void report(benchmark::State& state) const {
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall).count();
    const auto frames = static_cast<double>(state.iterations());
    state.counters["fps"] = frames / seconds;
    state.counters["cpu_ms/frame"] = 1000.0 * (processCpuSeconds() - cpu) / frames;
  }
};

// Rendering and read-back only (scene building included, as a demo would do it).
void BM_RenderOnly(benchmark::State& state) {
  Movie movie;
  Image image;
  renderer().render(movie.next(), movie.camera.view(), image);  // warm-up: shader variants compile
  const Meter meter;
  for (auto _ : state) {
    const SceneSnapshot scene = movie.next();
    renderer().render(scene, movie.camera.view(), image);
    benchmark::DoNotOptimize(image.rgba.data());
  }
  meter.report(state);
}
BENCHMARK(BM_RenderOnly)->Unit(benchmark::kMillisecond)->UseRealTime();

// What the frame's parts cost: the default frame with one part left out (or another
// anti-aliasing mode), same moving scene. 0 default, 1 no HUD/labels/scale bar, 2 no shadows,
// 3 no anti-aliasing, 4 no trails/paths/ghosts/curves, 5 nothing but ground and grid,
// 6 MSAA 4×, 7 2×2 supersampling of the whole frame.
void BM_RenderCost(benchmark::State& state) {
  const int variant = static_cast<int>(state.range(0));
  RendererOptions o;
  o.width = kWidth;
  o.height = kHeight;
  if (variant == 1 || variant == 5) o.drawHud = o.drawScaleBar = false, o.maxLabels = 0;
  if (variant == 2) o.drawShadows = false;
  if (variant == 3) o.antiAliasing = AntiAliasing::kNone;
  if (variant == 6) o.antiAliasing = AntiAliasing::kMsaa, o.samples = 4;
  if (variant == 7) o.antiAliasing = AntiAliasing::kSupersample;
  Renderer r(o);
  Movie movie;
  auto next = [&] {
    SceneSnapshot scene = movie.next();
    if (variant == 4 || variant == 5) {
      scene.trails.clear();
      scene.leaderPath.points.clear();
      scene.slots.clear();
      scene.plannedCurves.clear();
    }
    if (variant == 5) scene.vehicles.clear();
    return scene;
  };
  Image image;
  r.render(next(), movie.camera.view(), image);  // warm-up
  const Meter meter;
  for (auto _ : state) {
    const SceneSnapshot scene = next();
    r.render(scene, movie.camera.view(), image);
    benchmark::DoNotOptimize(image.rgba.data());
  }
  meter.report(state);
}
BENCHMARK(BM_RenderCost)->ArgName("variant")->DenseRange(0, 7)->Unit(benchmark::kMillisecond)->UseRealTime();

// One PNG encode on one thread, for settings (deflate 0 zlib / 1 stb, compression level, filter;
// filter -1 is stb's per-row choice).
void BM_EncodePng(benchmark::State& state) {
  const Image& image = sampleFrame();
  PngOptions png;
  png.deflate = state.range(0) == 0 ? PngDeflate::kZlib : PngDeflate::kStb;
  png.compressionLevel = static_cast<int>(state.range(1));
  png.filter = static_cast<int>(state.range(2));
  std::size_t bytes = 0;
  const Meter meter;
  for (auto _ : state) {
    const auto data = encodePng(image, png);
    bytes = data.size();
    benchmark::DoNotOptimize(data.data());
  }
  state.counters["KiB"] = static_cast<double>(bytes) / 1024.0;
  meter.report(state);
}
BENCHMARK(BM_EncodePng)
    ->ArgNames({"stb", "level", "filter"})
    ->Args({1, 8, -1})  // stb's defaults
    ->Args({1, 5, 0})   // stb's fastest
    ->Args({1, 5, 2})
    ->Args({0, 1, 0})   // the default: zlib level 1, no filter
    ->Args({0, 1, 2})
    ->Args({0, 1, 4})
    ->Args({0, 5, 0})
    ->Args({0, 6, -1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The writer's PNG settings of the pipeline benchmarks: 0 the defaults (zlib level 1, no filter),
// 1 stb's defaults (its own deflate at level 8, best filter per row: encoding dominates).
PngOptions pngSettings(std::int64_t which) {
  PngOptions png;
  if (which == 1) {
    png.deflate = PngDeflate::kStb;
    png.compressionLevel = 8;
    png.filter = -1;
  }
  return png;
}

// Counters of a writer run: encoding CPU per frame (the workers' thread clocks), the rest of the
// process CPU (rendering, llvmpipe's threads, copies), and the least frame time that much CPU
// allows on this machine's cores.
void writerCounters(benchmark::State& state, const PngSequenceWriter& writer) {
  const PngSequenceStats stats = writer.stats();
  const auto frames = static_cast<double>(state.iterations());
  const double encode = 1000.0 * stats.encodeCpuSeconds / frames;
  state.counters["encode_cpu_ms/frame"] = encode;
  state.counters["other_cpu_ms/frame"] = state.counters["cpu_ms/frame"].value - encode;
  state.counters["bound_ms/frame"] =
      state.counters["cpu_ms/frame"].value / std::max(1u, std::thread::hardware_concurrency());
  state.counters["blocked_ms/frame"] = 1000.0 * stats.blockedSeconds / frames;
  state.counters["KiB/frame"] = static_cast<double>(stats.bytes) / static_cast<double>(stats.frames) / 1024.0;
}

// Encoding and writing only: the same frame through the writer's threads.
// The writer cases of the encoding benchmarks: 1 or 2 encoder threads, our zlib settings (stb 0)
// or stb's own encoder (stb 1); 90 frames each, in wall time (the threads overlap).
void writerCases(benchmark::internal::Benchmark* b) {
  b->ArgNames({"threads", "stb"})->Args({1, 0})->Args({2, 0})->Args({1, 1})->Args({2, 1});
  b->Iterations(90)->Unit(benchmark::kMillisecond)->UseRealTime();
}

void BM_EncodeOnly(benchmark::State& state) {
  const Image& image = sampleFrame();
  PngSequenceWriterOptions options;
  options.dir = scratchDir("encode");
  options.threads = static_cast<int>(state.range(0));
  options.png = pngSettings(state.range(1));
  auto writer = std::make_unique<PngSequenceWriter>(options);
  const Meter meter;
  for (auto _ : state) {
    Image copy = writer->recycledImage();
    copy.resize(image.width, image.height);
    std::copy(image.rgba.begin(), image.rgba.end(), copy.rgba.begin());
    writer->submit(std::move(copy));
  }
  writer->finish();  // counted: every frame must be on disk
  meter.report(state);
  writerCounters(state, *writer);
  std::filesystem::remove_all(options.dir);
}
BENCHMARK(BM_EncodeOnly)->Apply(writerCases);

// The whole pipeline: render each frame and hand it to the writer (encoding overlaps rendering).
void BM_Pipeline(benchmark::State& state) {
  PngSequenceWriterOptions options;
  options.dir = scratchDir("pipeline");
  options.threads = static_cast<int>(state.range(0));
  options.png = pngSettings(state.range(1));
  auto writer = std::make_unique<PngSequenceWriter>(options);
  Movie movie;
  renderer().render(movie.next(), movie.camera.view());  // warm-up
  const Meter meter;
  for (auto _ : state) {
    const SceneSnapshot scene = movie.next();
    Image image = writer->recycledImage();
    renderer().render(scene, movie.camera.view(), image);
    writer->submit(std::move(image));
  }
  writer->finish();
  meter.report(state);
  writerCounters(state, *writer);
  std::filesystem::remove_all(options.dir);
}
BENCHMARK(BM_Pipeline)->Apply(writerCases);

}  // namespace

BENCHMARK_MAIN();
