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
#
# The large worlds (bench_world_large.cpp: 10 000 and 100 000 vehicles, bare / all / near) are
# their own command, with both precisions side by side (1 000 000 too with FORMATIONS_BENCH_1M=1):
#   for b in formations_benchmarks formations_benchmarks_float; do
#     build-release/tests/benchmarks/$b --benchmark_filter=BM_WorldStepLarge --benchmark_repetitions=3 \
#         --benchmark_report_aggregates_only=true --benchmark_out=$b.json --benchmark_out_format=json; done
#   python3 tests/benchmarks/summarize.py formations_benchmarks.json formations_benchmarks_float.json
find_package(benchmark QUIET)
if(NOT benchmark_FOUND)
  message(STATUS "Google Benchmark not found (apt-get install libbenchmark-dev): no benchmarks target")
  return()
endif()

# formations_benchmarks links the default adapter (double precision where bullet-float64 is
# found); formations_benchmarks_float is the same benchmarks against the single-precision
# adapter, for the float/double table (scripts/bench-precision runs both side by side).
set(_formations_bench_targets "")
set(_formations_bench_builds "formations_benchmarks=${FORMATIONS_ADAPTER}")
if(TARGET Formations::bullet AND NOT FORMATIONS_ADAPTER STREQUAL "Formations::bullet")
  list(APPEND _formations_bench_builds "formations_benchmarks_float=Formations::bullet")
endif()
foreach(build IN LISTS _formations_bench_builds)
  string(REPLACE "=" ";" build "${build}")
  list(GET build 0 name)
  list(GET build 1 adapter)
  add_executable(${name} bench_main.cpp scenes.cpp bench_team.cpp bench_world.cpp bench_world_large.cpp bench_io.cpp bench_plan.cpp)
  target_link_libraries(${name} PRIVATE ${adapter} Formations::scenario benchmark::benchmark formations_warnings)
  # tests/sweep_scene.h: the collision sweep's scenes, shared with the planning benchmark.
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE FORMATIONS_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets")
  list(APPEND _formations_bench_targets ${name})
endforeach()
add_custom_target(benchmarks DEPENDS ${_formations_bench_targets})
