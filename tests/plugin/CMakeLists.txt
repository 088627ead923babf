# Bullet adapter tests (FormationAction in a real btDiscreteDynamicsWorld), once per adapter
# (formations_add_adapter_test: formations_bullet_tests and formations_bullet_tests_float).
formations_add_adapter_test(formations_bullet_tests SOURCES test_formation_action.cpp test_true_velocities.cpp
                            test_residency.cpp)

# The adapter's documented Release behaviour (misuse reported, not asserted): its own source
# compiled once more with NDEBUG for this test, since every CI build keeps the asserts.
foreach(bullet IN ITEMS Double Single)
  if(NOT TARGET Formations::Bullet${bullet})
    continue()
  endif()
  set(name formations_bullet_release_tests)
  set(prefix "")
  if(bullet STREQUAL "Single")
    set(name formations_bullet_release_tests_float)
    set(prefix PREFIX float)
  endif()
  formations_add_test(${name}
    SOURCES test_formation_action_release.cpp ${PROJECT_SOURCE_DIR}/plugin/src/formation_action.cpp
            ${PROJECT_SOURCE_DIR}/plugin/src/residency.cpp ${PROJECT_SOURCE_DIR}/plugin/src/vehicle_grid.cpp
            ${PROJECT_SOURCE_DIR}/plugin/src/insertion_order.cpp
    LIBS Formations::core Formations::Bullet${bullet} ${prefix})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/plugin/include)
  target_compile_definitions(${name} PRIVATE NDEBUG)
endforeach()

# Scenario loading, validation and telemetry tests.
formations_add_test(formations_scenario_tests SOURCES test_scenario.cpp LIBS Formations::scenario)
# Input that used to crash or mislead the loader (deep nesting, huge values, wrong messages).
formations_add_test(formations_scenario_input_tests SOURCES test_scenario_input.cpp LIBS Formations::scenario)
target_compile_definitions(formations_scenario_input_tests PRIVATE
  FORMATIONS_FUZZ_REGRESSIONS="${PROJECT_SOURCE_DIR}/tests/fuzz/regressions/scenario")

# Collision-regression suite for acquisition (seeded random scenes in a real Bullet world), once
# per adapter; with it, BulletPlanChecker asked directly (clearance, inflation,
# firstConflictMotion) and the constructed deadlock scenes that form (test_deadlock_scenes.cpp).
# The full sweep (label "sweep", left out of scripts/test; scripts/collision-sweep) runs with the
# default adapter only.
formations_add_adapter_test(formations_collision_tests SOURCES test_collision_regression.cpp test_plan_checker.cpp
                            test_switch_check.cpp test_deadlock_scenes.cpp)
if(FORMATIONS_ADAPTER)
  formations_add_test(formations_collision_sweep SOURCES test_collision_regression.cpp LIBS ${FORMATIONS_ADAPTER}
                      LABELS sweep)
  target_compile_definitions(formations_collision_sweep PRIVATE FORMATIONS_COLLISION_SWEEP)
  # Constructed deadlock scenes the planner does not resolve yet (label "open", left out of
  # scripts/test and scripts/test-sanitizers with the sweep; `ctest -L open` runs them).
  formations_add_test(formations_deadlock_open SOURCES test_deadlock_open.cpp LIBS ${FORMATIONS_ADAPTER}
                      LABELS open)
endif()
