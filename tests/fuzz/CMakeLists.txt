# libFuzzer targets, added by the top level when FORMATIONS_FUZZ is ON (clang only). Every
# target of such a build is compiled with -fsanitize=fuzzer-no-link,address,undefined
# (cmake/FormationsSanitizers.cmake); the fuzzers add libFuzzer's main.
#   formations_fuzz_scenario  parseScenario on arbitrary text: only ScenarioError may escape
#   formations_fuzz_team      Team(TeamSpec) from arbitrary numbers: only ConfigError may escape,
#                             then 300 steps with finite poses and controls, within their
#                             limits (the team's count and tests/motion_check.h on the poses)
# scripts/fuzz [SECONDS] builds both and fuzzes each for SECONDS. Inputs that crashed are kept
# under regressions/<name>/; ctest (label fuzz) replays them together with the seeds.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "tests/fuzz needs clang (libFuzzer)")
endif()

# formations_add_fuzzer(NAME SOURCE LIBS... SEEDS dir...): the fuzzer formations_fuzz_NAME and a
# ctest test that runs it once over its seeds and regressions/NAME (no fuzzing).
function(formations_add_fuzzer name source)
  cmake_parse_arguments(ARG "" "" "LIBS;SEEDS" ${ARGN})
  set(target formations_fuzz_${name})
  add_executable(${target} ${source})
  target_link_libraries(${target} PRIVATE ${ARG_LIBS} formations_warnings)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # tests/motion_check.h
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  add_test(NAME ${target}_replay
           COMMAND ${target} -runs=0 -timeout=10 "${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name}" ${ARG_SEEDS})
  set_tests_properties(${target}_replay PROPERTIES LABELS fuzz TIMEOUT 300)
endfunction()

formations_add_fuzzer(scenario fuzz_scenario.cpp LIBS Formations::scenario
  SEEDS "${PROJECT_SOURCE_DIR}/assets/scenarios" "${CMAKE_CURRENT_SOURCE_DIR}/seeds/scenario")
formations_add_fuzzer(team fuzz_team.cpp LIBS Formations::core
  SEEDS "${CMAKE_CURRENT_SOURCE_DIR}/seeds/team")
