# A program that mixes Bullet precisions, one way per -DMIX=...; every one must fail to build,
# naming the precision (run by tests/cmake_export/mixed.cmake, the ctest formations_bullet_mixed):
#   double_adapter_default_bullet  Formations::bullet_double beside find_package(Bullet)'s
#                                  single-precision ${BULLET_LIBRARIES} (the README's snippet
#                                  with the wrong target): #error from the adapter's headers;
#   single_adapter_float64_bullet  Formations::bullet in a program compiled and linked with
#                                  bullet-float64 (pkg-config): the headers' static_assert;
#   single_adapter_float64_libraries  Formations::bullet beside the -float64 libraries by name;
#   both_adapters                  Formations::bullet and Formations::bullet_double: CMake stops
#                                  at generate time (FORMATIONS_BULLET_PRECISION disagrees).
cmake_minimum_required(VERSION 3.25)
project(FormationsMixed LANGUAGES CXX)
set(MIX "" CACHE STRING "the way this program mixes precisions")

add_executable(mixed main.cpp)
if(MIX STREQUAL "double_adapter_default_bullet")
  find_package(Bullet REQUIRED)
  find_package(Formations REQUIRED COMPONENTS core bullet_double)
  target_include_directories(mixed PRIVATE ${BULLET_INCLUDE_DIRS})
  target_link_libraries(mixed PRIVATE ${BULLET_LIBRARIES} Formations::bullet_double)
elseif(MIX STREQUAL "single_adapter_float64_bullet")
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(BULLET64 REQUIRED IMPORTED_TARGET bullet-float64)
  find_package(Formations REQUIRED COMPONENTS core bullet)
  target_link_libraries(mixed PRIVATE PkgConfig::BULLET64 Formations::bullet)
elseif(MIX STREQUAL "single_adapter_float64_libraries")
  find_package(Formations REQUIRED COMPONENTS core bullet)
  target_link_libraries(mixed PRIVATE BulletDynamics-float64 BulletCollision-float64 LinearMath-float64 Formations::bullet)
elseif(MIX STREQUAL "both_adapters")
  find_package(Formations REQUIRED COMPONENTS core bullet bullet_double)
  target_link_libraries(mixed PRIVATE Formations::bullet Formations::bullet_double)
else()
  message(FATAL_ERROR "MIX=${MIX}: expected double_adapter_default_bullet, single_adapter_float64_bullet, "
                      "single_adapter_float64_libraries or both_adapters")
endif()
