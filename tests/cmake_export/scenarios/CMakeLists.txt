# A user project that guards its scenes with formations_add_scenario_test from the installed
# (and, in formations_cmake_export_shared_moved, moved) package. Run by ../scenarios.cmake, which
# checks that the `expect_pass` cases pass and that each `expect_fail` case fails with its exit
# code and a line naming its cause. By hand:
#   cmake -S tests/cmake_export/scenarios -B /tmp/scenes -DCMAKE_PREFIX_PATH=/tmp/formations
#   ctest --test-dir /tmp/scenes -L expect_pass
cmake_minimum_required(VERSION 3.25)
project(FormationsScenarioConsumer LANGUAGES CXX)

find_package(Formations 0.1 REQUIRED)
enable_testing()

# Passing scenes: the statements hold with margin (measured: in formation at 11.9 s and 15.0 s;
# largest static error 2.6e-6 m after acquiring, 6.9e-7 m after the switch; switching 6.9e-7 m).
formations_add_scenario_test(NAME vee_acquire SCENARIO vee_acquire.json LABELS expect_pass
  NO_CONTACTS FORMATION_BY 14 MAX_STATIC_ERROR 5e-3)
formations_add_scenario_test(NAME vee_to_line SCENARIO vee_to_line.json LABELS expect_pass
  NO_CONTACTS FORMATION_BY 16 MAX_STATIC_ERROR 1e-5 MAX_SWITCH_ERROR 1e-3)
# Determinism: a straight leader with followers in their slots. After a change meant to alter its
# telemetry: cmake --build <this build> --target formations_write_goldens, or
#   formation_check straight_line.json --write-golden straight_line.golden
formations_add_scenario_test(NAME straight_line_golden SCENARIO straight_line.json GOLDEN straight_line.golden
  LABELS expect_pass)

# Scenes that must fail, one cause each.
# Two followers of different types (so that slot assignment cannot swap them) cross each
# other's path to their slots, mirror images of each other, with collision checking off.
formations_add_scenario_test(NAME crossing_contact SCENARIO crossing.json NO_CONTACTS LABELS expect_fail)
# The acquisition ends at 11.9 s; f3, 30 m behind its slot and at most 7 m/s faster than the
# leader, cannot be in it before 4.3 s.
formations_add_scenario_test(NAME vee_acquire_late SCENARIO vee_acquire.json FORMATION_BY 3 LABELS expect_fail)
# The testing aid: limits shrunk to a tenth (u in [7.85, 9.15] m/s, |K| <= 0.02 1/m), which
# catching up from 30 m behind leaves.
formations_add_scenario_test(NAME vee_acquire_limits SCENARIO vee_acquire.json LABELS expect_fail
  ARGS --debug-limits-scale 0.1)
# Switching error 6.9e-7 m.
formations_add_scenario_test(NAME vee_to_line_switch_error SCENARIO vee_to_line.json MAX_SWITCH_ERROR 1e-9
  LABELS expect_fail)
# The leader speeds up from 10 to 10.5 m/s at t = 5 s.
formations_add_scenario_test(NAME straight_line_changed SCENARIO straight_line_changed.json
  GOLDEN straight_line.golden LABELS expect_fail)
