formations_add_test(formations_core_tests
  SOURCES test_arc.cpp test_leader_path.cpp test_static_formation.cpp test_admissible.cpp
          test_switching.cpp test_leader_controller.cpp test_acquisition.cpp
          test_parallel.cpp test_clamp.cpp test_long_run.cpp test_motion_check.cpp
          test_assignment.cpp test_team_api.cpp test_limit_gate.cpp test_clearance.cpp
          test_spec_check.cpp test_fallback.cpp test_scheduler.cpp test_slot_trades.cpp
  LIBS Formations::core)
