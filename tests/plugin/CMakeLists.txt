# Bullet adapter tests (FormationAction in a real btDiscreteDynamicsWorld).
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/test_formation_action.cpp")
  formations_add_test(formations_bullet_tests SOURCES test_formation_action.cpp LIBS Formations::bullet)
endif()

# Scenario loading, validation and telemetry tests.
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/test_scenario.cpp")
  formations_add_test(formations_scenario_tests SOURCES test_scenario.cpp LIBS Formations::scenario)
endif()
