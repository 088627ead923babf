# The Bullet adapter (FormationAction, BulletPlanChecker), built from the same sources once per
# Bullet build found (cmake/FormationsBullet.cmake):
#   Formations::bullet         single precision, Debian's default Bullet (pkg-config bullet);
#   Formations::bullet_double  double precision, bullet-float64 (-DBT_USE_DOUBLE_PRECISION).
# Each links the core and its own Bullet, and tells its consumers which precision it is
# (FORMATIONS_BULLET_ADAPTER_SINGLE or _DOUBLE, checked by formations/bullet/precision.h;
# INTERFACE_FORMATIONS_BULLET_PRECISION, which CMake requires to agree over a target's links).
set(FORMATIONS_BULLET_ADAPTERS "" CACHE INTERNAL "the adapter targets built (Formations::bullet, Formations::bullet_double)")
set(_formations_adapters "")
foreach(precision IN ITEMS single double)
  if(precision STREQUAL "single")
    set(target formations_bullet)
    set(export bullet)
    set(bullet Formations::BulletSingle)
    set(module bullet)
  else()
    set(target formations_bullet_double)
    set(export bullet_double)
    set(bullet Formations::BulletDouble)
    set(module bullet-float64)
  endif()
  if(NOT TARGET ${bullet})
    message(STATUS "Formations::${export} (${precision}-precision adapter) left out: pkg-config module "
                   "${module} not found (apt-get install libbullet-dev pkg-config)")
    continue()
  endif()
  add_library(${target} src/formation_action.cpp src/residency.cpp src/vehicle_grid.cpp src/plan_checker.cpp
                        src/dynamics_world.cpp src/insertion_order.cpp)
  add_library(Formations::${export} ALIAS ${target})
  string(TOUPPER "${precision}" upper)
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export} OUTPUT_NAME ${target}
    INTERFACE_FORMATIONS_BULLET_PRECISION ${precision}
    COMPATIBLE_INTERFACE_STRING FORMATIONS_BULLET_PRECISION)
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_definitions(${target} PUBLIC FORMATIONS_BULLET_ADAPTER_${upper})
  formations_bullet_mix_check(${target} ${precision})
  target_link_libraries(${target} PUBLIC Formations::core ${bullet}
                        PRIVATE $<BUILD_INTERFACE:formations_warnings>)
  install(TARGETS ${target} EXPORT FormationsTargets)
  list(APPEND _formations_adapters Formations::${export})
endforeach()
set(FORMATIONS_BULLET_ADAPTERS "${_formations_adapters}" CACHE INTERNAL "the adapter targets built")

# Formations::scenario: JSON scenario files -> TeamSpec, telemetry CSV and summary JSON writers.
find_package(nlohmann_json 3 REQUIRED)
add_library(formations_scenario src/json_document.cpp src/json_fields.cpp src/scenario.cpp src/scenario_sections.cpp
                               src/telemetry.cpp src/events_csv.cpp src/staged_file.cpp)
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
