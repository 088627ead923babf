# formation_demo: runs a scenario file in a Bullet world, writes telemetry.csv, events.csv and summary.json.
# scenario_run.cpp is what both tools share: the command line, signals, loading, the world and the
# output folder (lock, staging, budget).
add_executable(formations_demo formation_demo.cpp scenario_run.cpp output_budget.cpp run_folder.cpp telemetry_output.cpp)
set_target_properties(formations_demo PROPERTIES
  OUTPUT_NAME formation_demo
  RUNTIME_OUTPUT_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
target_link_libraries(formations_demo PRIVATE Formations::scenario ${FORMATIONS_ADAPTER} formations_warnings)
# Where the built-in scenarios live; the FORMATIONS_ASSETS_DIR environment variable overrides it
# (the same variable tells the render library where meshes/ is).
target_compile_definitions(formations_demo PRIVATE FORMATIONS_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets")
# Frames, plots and video (render_output.h): on by default, --no-render turns them off.
target_sources(formations_demo PRIVATE render_output.cpp)
target_link_libraries(formations_demo PRIVATE Formations::render)

# formation_check: runs a scenario headless as formation_demo does and checks what the command
# line states (contacts, limits, formation time, error bounds, golden telemetry); installed and
# exported as Formations::formation_check for formations_add_scenario_test
# (cmake/FormationsScenarioTest.cmake).
add_executable(formations_check formation_check.cpp scenario_check.cpp golden.cpp render_output.cpp
               scenario_run.cpp output_budget.cpp run_folder.cpp telemetry_output.cpp)
add_executable(Formations::formation_check ALIAS formations_check)
set_target_properties(formations_check PROPERTIES
  OUTPUT_NAME formation_check EXPORT_NAME formation_check
  RUNTIME_OUTPUT_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
target_link_libraries(formations_check PRIVATE Formations::scenario ${FORMATIONS_ADAPTER} Formations::render formations_warnings)
target_compile_definitions(formations_check PRIVATE FORMATIONS_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets")
install(TARGETS formations_check EXPORT FormationsTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# formations_add_scenario_test() for the project's own scenes (tests/demo/scenarios.cmake).
include(FormationsScenarioTest)

# formation_sweep: the acquisition sweep as a user command (scene families by seed, checked and
# unchecked runs, one CSV row per scene, --shard K/N and `merge`).
add_executable(formations_sweep formation_sweep.cpp sweep_family.cpp sweep_robust.cpp sweep_run.cpp scenario_run.cpp render_output.cpp output_budget.cpp
               run_folder.cpp telemetry_output.cpp)
set_target_properties(formations_sweep PROPERTIES
  OUTPUT_NAME formation_sweep
  RUNTIME_OUTPUT_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
target_link_libraries(formations_sweep PRIVATE Formations::scenario ${FORMATIONS_ADAPTER} Formations::render formations_warnings)
target_compile_definitions(formations_sweep PRIVATE FORMATIONS_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets")
install(TARGETS formations_sweep RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
