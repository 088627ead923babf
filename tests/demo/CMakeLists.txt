# formation_demo end to end (the real binary) and the acceptance runs on the shipped scenarios.
find_package(nlohmann_json 3 REQUIRED)
formations_add_test(formations_demo_tests SOURCES test_demo.cpp LIBS nlohmann_json::nlohmann_json)
formations_add_test(formations_acceptance_tests SOURCES test_acceptance.cpp LIBS nlohmann_json::nlohmann_json)
# Every exit code and their precedence (FORMATIONS_DEBUG_FORCE_LIMIT_VIOLATION forces 4).
formations_add_test(formations_demo_exit_tests SOURCES test_exit_codes.cpp LIBS nlohmann_json::nlohmann_json)
formations_add_test(formations_guarantee_tests SOURCES test_guarantees.cpp LIBS nlohmann_json::nlohmann_json)
foreach(test formations_demo_tests formations_acceptance_tests formations_demo_exit_tests formations_guarantee_tests)
  target_compile_definitions(${test} PRIVATE FORMATIONS_DEMO_EXE="$<TARGET_FILE:formations_demo>")
  add_dependencies(${test} formations_demo)
endforeach()
target_compile_definitions(formations_guarantee_tests PRIVATE FORMATIONS_CHECK_EXE="$<TARGET_FILE:formations_check>"
  FORMATIONS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(formations_guarantee_tests formations_check)
# The long property check: 5000 random valid scenes (label "random_sweep", left out of
# scripts/test like the collision sweep; ctest -L random_sweep).
add_test(NAME random_sweep/RandomValidScenes5000
         COMMAND formations_guarantee_tests --gtest_filter=Guarantees.RandomValidScenes)
set_tests_properties(random_sweep/RandomValidScenes5000 PROPERTIES ENVIRONMENT "FORMATIONS_RANDOM_SCENES=5000"
                     LABELS random_sweep TIMEOUT 14400)
# Frames, plots and video through the real binary; PNGs read back with stb_image.
find_path(FORMATIONS_STB_IMAGE_DIR stb_image.h PATH_SUFFIXES stb REQUIRED DOC "libstb-dev (stb_image.h)")
formations_add_test(formations_demo_render_tests SOURCES test_render_output.cpp LIBS nlohmann_json::nlohmann_json)
target_include_directories(formations_demo_render_tests SYSTEM PRIVATE ${FORMATIONS_STB_IMAGE_DIR})
target_compile_definitions(formations_demo_render_tests PRIVATE FORMATIONS_DEMO_EXE="$<TARGET_FILE:formations_demo>")
add_dependencies(formations_demo_render_tests formations_demo)
# --telemetry-every and --telemetry-vehicles through the real binary.
formations_add_test(formations_demo_telemetry_tests SOURCES test_telemetry_flags.cpp LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(formations_demo_telemetry_tests PRIVATE FORMATIONS_DEMO_EXE="$<TARGET_FILE:formations_demo>")
add_dependencies(formations_demo_telemetry_tests formations_demo)
# formations_soak (scripts/soak): a 24-hour simulated run without rendering, reporting resident
# memory every simulated hour and the static formation error. Not a ctest test (minutes of CPU).
add_executable(formations_soak soak.cpp)
target_link_libraries(formations_soak PRIVATE ${FORMATIONS_ADAPTER} Formations::scenario formations_warnings)
target_compile_definitions(formations_soak PRIVATE FORMATIONS_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets")
# --threads through the real binary: identical output for every thread count.
formations_add_test(formations_demo_threads_tests SOURCES test_threads.cpp LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(formations_demo_threads_tests PRIVATE FORMATIONS_DEMO_EXE="$<TARGET_FILE:formations_demo>")
add_dependencies(formations_demo_threads_tests formations_demo)
# --residency through the real binary: the same output with all and near.
formations_add_test(formations_demo_residency_tests SOURCES test_residency_flag.cpp LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(formations_demo_residency_tests PRIVATE FORMATIONS_DEMO_EXE="$<TARGET_FILE:formations_demo>")
add_dependencies(formations_demo_residency_tests formations_demo)
# The shipped scenes through formations_add_scenario_test (formation_check from the build tree).
include("${CMAKE_CURRENT_SOURCE_DIR}/scenarios.cmake")
# Scenes that once broke a guarantee (limits, contacts), kept as formation_check cases.
include("${CMAKE_CURRENT_SOURCE_DIR}/scenes/scenes.cmake")
# formation_check (demo/formation_check.cpp) and the formation time, through the real binaries;
# the golden files' hash also as a unit.
formations_add_test(formations_check_tests SOURCES test_check.cpp test_formation_time.cpp test_golden.cpp
                    ${PROJECT_SOURCE_DIR}/demo/golden.cpp ${PROJECT_SOURCE_DIR}/demo/scenario_check.cpp
                    LIBS nlohmann_json::nlohmann_json ${FORMATIONS_ADAPTER} Formations::scenario)
target_include_directories(formations_check_tests PRIVATE ${PROJECT_SOURCE_DIR}/demo)
target_compile_definitions(formations_check_tests PRIVATE FORMATIONS_DEMO_EXE="$<TARGET_FILE:formations_demo>"
  FORMATIONS_CHECK_EXE="$<TARGET_FILE:formations_check>" FORMATIONS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(formations_check_tests formations_demo formations_check)
# formation_sweep (demo/formation_sweep.cpp) through the real binary: shards and merge, a row
# against its scene run alone by formation_check, bad arguments.
formations_add_test(formations_sweep_tests SOURCES test_sweep.cpp LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(formations_sweep_tests PRIVATE FORMATIONS_SWEEP_EXE="$<TARGET_FILE:formations_sweep>"
  FORMATIONS_DEMO_EXE="$<TARGET_FILE:formations_demo>" FORMATIONS_CHECK_EXE="$<TARGET_FILE:formations_check>"
  FORMATIONS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(formations_sweep_tests formations_sweep formations_check)
# events.csv through the real binaries: against summary.json, the telemetry and the printed lines;
# the same bytes from both tools, twice, at any thread count and with the telemetry flags.
formations_add_test(formations_demo_events_tests SOURCES test_events.cpp LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(formations_demo_events_tests PRIVATE FORMATIONS_DEMO_EXE="$<TARGET_FILE:formations_demo>"
  FORMATIONS_CHECK_EXE="$<TARGET_FILE:formations_check>" FORMATIONS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(formations_demo_events_tests formations_demo formations_check)
# The output folder through the real binary: the lock, staging, and what an interrupt leaves.
formations_add_test(formations_demo_folder_tests SOURCES test_run_folder.cpp LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(formations_demo_folder_tests PRIVATE FORMATIONS_DEMO_EXE="$<TARGET_FILE:formations_demo>")
add_dependencies(formations_demo_folder_tests formations_demo)
# The demo once more against the single-precision adapter: its telemetry on every shipped
# scenario (static, switching and acquiring formations) must be byte-identical to the default
# demo's (the double-precision adapter), since the core decides every pose.
if(TARGET Formations::bullet AND TARGET Formations::bullet_double)
  get_target_property(demo_sources formations_demo SOURCES)
  list(TRANSFORM demo_sources PREPEND "${PROJECT_SOURCE_DIR}/demo/")
  add_executable(formations_demo_float ${demo_sources})
  target_link_libraries(formations_demo_float PRIVATE Formations::scenario Formations::bullet Formations::render
                        formations_warnings)
  target_compile_definitions(formations_demo_float PRIVATE FORMATIONS_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets")
  add_test(NAME formations_demo_precision_telemetry
    COMMAND "${CMAKE_COMMAND}" "-DDEMO_DOUBLE=$<TARGET_FILE:formations_demo>"
      "-DDEMO_FLOAT=$<TARGET_FILE:formations_demo_float>" "-DSCENARIOS=${PROJECT_SOURCE_DIR}/assets/scenarios"
      "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/precision_telemetry"
      -P "${CMAKE_CURRENT_SOURCE_DIR}/precision_telemetry.cmake")
  set_tests_properties(formations_demo_precision_telemetry PROPERTIES TIMEOUT 600 LABELS float)
endif()
