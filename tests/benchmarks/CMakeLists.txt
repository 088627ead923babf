# formations_benchmarks (Google Benchmark, Debian's libbenchmark-dev): follower updates per mode,
# whole Bullet world steps with 100 to 100 000 kinematic vehicles (bare vs FormationAction),
# Bullet's broadphase choices, leader history memory, scenario loading, telemetry writing and
# collision-checked acquisition planning. Not run by ctest. Build and run (Release):
#
#   cmake -S . -B build-release -DCMAKE_BUILD_TYPE=Release && cmake --build build-release --target benchmarks
#   build-release/tests/benchmarks/formations_benchmarks --benchmark_repetitions=5 \
#       --benchmark_report_aggregates_only=true --benchmark_out=bench.json --benchmark_out_format=json
#   python3 tests/benchmarks/summarize.py bench.json      # medians, per-vehicle ns, ratios
#
# --benchmark_filter=REGEX picks some (e.g. 'BM_WorldStep/' or 'BM_Follower').
find_package(benchmark QUIET)
if(NOT benchmark_FOUND)
  message(STATUS "Google Benchmark not found (apt-get install libbenchmark-dev): no benchmarks target")
  return()
endif()

add_executable(formations_benchmarks
  bench_main.cpp scenes.cpp bench_team.cpp bench_world.cpp bench_io.cpp bench_plan.cpp)
target_link_libraries(formations_benchmarks PRIVATE
  Formations::bullet Formations::scenario benchmark::benchmark formations_warnings)
# tests/sweep_scene.h: the collision sweep's scenes, shared with the planning benchmark.
target_include_directories(formations_benchmarks PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(formations_benchmarks PRIVATE FORMATIONS_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets")
add_custom_target(benchmarks DEPENDS formations_benchmarks)
