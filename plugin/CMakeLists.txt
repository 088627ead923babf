# Formations::bullet: the Bullet adapter (FormationAction). Links the core and double-precision Bullet.
add_library(formations_bullet src/formation_action.cpp src/plan_checker.cpp)
add_library(Formations::bullet ALIAS formations_bullet)
set_target_properties(formations_bullet PROPERTIES EXPORT_NAME bullet OUTPUT_NAME formations_bullet)
target_include_directories(formations_bullet PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(formations_bullet PUBLIC Formations::core Formations::BulletDouble
                      PRIVATE $<BUILD_INTERFACE:formations_warnings>)
install(TARGETS formations_bullet EXPORT FormationsTargets)

# Formations::scenario: JSON scenario files -> TeamSpec, telemetry CSV and summary JSON writers.
find_package(nlohmann_json 3 REQUIRED)
add_library(formations_scenario src/scenario.cpp src/telemetry.cpp)
add_library(Formations::scenario ALIAS formations_scenario)
set_target_properties(formations_scenario PROPERTIES EXPORT_NAME scenario OUTPUT_NAME formations_scenario)
target_include_directories(formations_scenario PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# nlohmann_json is header-only and used only in the .cpp files: consumers of the installed
# package need neither it nor the warnings.
target_link_libraries(formations_scenario PUBLIC Formations::core
                      PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> $<BUILD_INTERFACE:formations_warnings>)
install(TARGETS formations_scenario EXPORT FormationsTargets)

install(DIRECTORY include/formations DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
