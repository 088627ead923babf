# Bullet adapter tests (FormationAction in a real btDiscreteDynamicsWorld).
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/test_formation_action.cpp")
  formations_add_test(formations_bullet_tests SOURCES test_formation_action.cpp LIBS Formations::bullet)
endif()

# The adapter's documented Release behaviour (misuse reported, not asserted): its own source
# compiled once more with NDEBUG for this test, since every CI build keeps the asserts.
formations_add_test(formations_bullet_release_tests
  SOURCES test_formation_action_release.cpp ${PROJECT_SOURCE_DIR}/plugin/src/formation_action.cpp
  LIBS Formations::core Formations::BulletDouble)
target_include_directories(formations_bullet_release_tests PRIVATE ${PROJECT_SOURCE_DIR}/plugin/include)
target_compile_definitions(formations_bullet_release_tests PRIVATE NDEBUG)

# Scenario loading, validation and telemetry tests.
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/test_scenario.cpp")
  formations_add_test(formations_scenario_tests SOURCES test_scenario.cpp LIBS Formations::scenario)
endif()
# Input that used to crash or mislead the loader (deep nesting, huge values, wrong messages).
formations_add_test(formations_scenario_input_tests SOURCES test_scenario_input.cpp LIBS Formations::scenario)
target_compile_definitions(formations_scenario_input_tests PRIVATE
  FORMATIONS_FUZZ_REGRESSIONS="${PROJECT_SOURCE_DIR}/tests/fuzz/regressions/scenario")

# Collision-regression suite for acquisition (seeded random scenes in a real Bullet world): the
# CI part, and the full sweep (label "sweep", left out of scripts/test; scripts/collision-sweep).
# With them, BulletPlanChecker asked directly (clearance, inflation, firstConflictMotion).
formations_add_test(formations_collision_tests SOURCES test_collision_regression.cpp test_plan_checker.cpp
                    LIBS Formations::bullet)
formations_add_test(formations_collision_sweep SOURCES test_collision_regression.cpp LIBS Formations::bullet
                    LABELS sweep)
target_compile_definitions(formations_collision_sweep PRIVATE FORMATIONS_COLLISION_SWEEP)
