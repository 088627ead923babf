# Formations::core: the pure math (simple-car arcs, LeaderPath, control laws, Team). Links Eigen
# and the system's threads (Team's parallel follower updates).
find_package(Threads REQUIRED)
# Team's stages live in src/team/ and src/acquisition/, one concept a file (private headers beside them).
add_library(formations_core
  src/arc.cpp src/leader_path.cpp src/admissible.cpp src/clearance.cpp src/leader_controller.cpp
  src/switching.cpp src/hermite.cpp src/assignment.cpp
  src/team/team.cpp src/team/spec_check.cpp src/team/construct.cpp src/team/event_log.cpp src/team/switch_schedule.cpp
  src/team/leader_governor.cpp src/team/static_rows.cpp src/team/follower_advance.cpp
  src/team/parallel_advance.cpp src/team/worker_pool.cpp
  src/acquisition/planner.cpp src/acquisition/fallback.cpp src/acquisition/checked_queries.cpp
  src/acquisition/slot_trades.cpp src/acquisition/scheduler.cpp)
add_library(Formations::core ALIAS formations_core)
set_target_properties(formations_core PROPERTIES EXPORT_NAME core OUTPUT_NAME formations_core)
target_include_directories(formations_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(formations_core PUBLIC Eigen3::Eigen Threads::Threads PRIVATE $<BUILD_INTERFACE:formations_warnings>)
target_compile_features(formations_core PUBLIC cxx_std_17)
# Bit-identical results (row mates, thread counts, the same scenario on every run) need a·b + c
# rounded twice: no fused multiply-add, whatever the compiler's default or the target's ISA.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(formations_core PRIVATE -ffp-contract=off)
endif()
install(TARGETS formations_core EXPORT FormationsTargets)
install(DIRECTORY include/formations DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
