# Bullet adapter tests (FormationAction in a real btDiscreteDynamicsWorld).
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/test_formation_action.cpp")
  formations_add_test(formations_bullet_tests SOURCES test_formation_action.cpp LIBS Formations::bullet)
endif()

# Scenario loading, validation and telemetry tests.
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/test_scenario.cpp")
  formations_add_test(formations_scenario_tests SOURCES test_scenario.cpp LIBS Formations::scenario)
endif()

# Collision-regression suite for acquisition (seeded random scenes in a real Bullet world): the
# CI part, and the full sweep (label "sweep", left out of scripts/test; scripts/collision-sweep).
formations_add_test(formations_collision_tests SOURCES test_collision_regression.cpp LIBS Formations::bullet)
formations_add_test(formations_collision_sweep SOURCES test_collision_regression.cpp LIBS Formations::bullet
                    LABELS sweep)
target_compile_definitions(formations_collision_sweep PRIVATE FORMATIONS_COLLISION_SWEEP)
