# The project's own scenes as formations_add_scenario_test cases (label `scene`): formation_check
# from the build tree runs each and fails, naming the vehicle, the time and the value, when a
# statement below stops holding. `ctest -L scene` runs them (about 5 s of CPU in all).
#
# Error bounds are the project's guarantees, not the measured values: static error <= 1e-6 m
# behind a turning leader (the soak's bound; measured 1.8e-10 and 3.0e-10 m), <= 1e-5 m after
# switches (measured 5.1e-7 m) and 5e-3 m after an acquisition (its completion tolerance;
# measured 7.7e-7 m); switching error <= 1e-3 m (measured 5.5e-7 m). Formation times: 0 where
# every follower starts and stays in its slot; else the measured time (the end of the last
# switch, or of the re-acquisition after paper_fig1_acquire's disturbance at 120 s) plus a
# margin for planning changes.
set(_formations_scenes "${PROJECT_SOURCE_DIR}/assets/scenarios")
formations_add_scenario_test(NAME scene/default SCENARIO "${_formations_scenes}/default.json" LABELS scene
  NO_CONTACTS FORMATION_BY 15 MAX_STATIC_ERROR 1e-5 MAX_SWITCH_ERROR 1e-3)
formations_add_scenario_test(NAME scene/paper_fig4 SCENARIO "${_formations_scenes}/paper_fig4.json" LABELS scene
  NO_CONTACTS FORMATION_BY 0 MAX_STATIC_ERROR 1e-6)
formations_add_scenario_test(NAME scene/paper_fig5 SCENARIO "${_formations_scenes}/paper_fig5.json" LABELS scene
  NO_CONTACTS FORMATION_BY 115 MAX_STATIC_ERROR 1e-5 MAX_SWITCH_ERROR 1e-3)
formations_add_scenario_test(NAME scene/paper_fig1_acquire SCENARIO "${_formations_scenes}/paper_fig1_acquire.json"
  LABELS scene NO_CONTACTS FORMATION_BY 130 MAX_STATIC_ERROR 5e-3)
formations_add_scenario_test(NAME scene/scripted_turns SCENARIO "${_formations_scenes}/scripted_turns.json" LABELS scene
  NO_CONTACTS FORMATION_BY 0 MAX_STATIC_ERROR 1e-6)
# A vee-to-line switch in which followers 0 and 1 trade sides: their profiles meet, the check at
# the switch's start reroutes one of them, and no bodies touch.
formations_add_scenario_test(NAME scene/crossing_switch SCENARIO "${_formations_scenes}/crossing_switch.json"
  LABELS scene NO_CONTACTS FORMATION_BY 15 MAX_STATIC_ERROR 5e-3 MAX_SWITCH_ERROR 1e-3)
# Determinism across changes: a straight leader with followers in their slots, whose telemetry
# no planning or leader-curvature change touches. After a change meant to alter it:
#   cmake --build build --target write_golden_scene_straight_line_golden
formations_add_scenario_test(NAME scene/straight_line_golden LABELS scene
  SCENARIO "${PROJECT_SOURCE_DIR}/tests/cmake_export/scenarios/straight_line.json"
  GOLDEN "${PROJECT_SOURCE_DIR}/tests/cmake_export/scenarios/straight_line.golden")
unset(_formations_scenes)
