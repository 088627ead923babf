cmake_minimum_required(VERSION 3.25)
project(Formations VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Exact curvilinear formations of simple cars as a Bullet action")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
# Asserts stay on in RelWithDebInfo (programmer errors must be caught outside Debug too).
string(REPLACE "-DNDEBUG" "" CMAKE_CXX_FLAGS_RELWITHDEBINFO "${CMAKE_CXX_FLAGS_RELWITHDEBINFO}")

option(BUILD_SHARED_LIBS "Build shared libraries" OFF)
option(FORMATIONS_WERROR "Treat warnings as errors" ON)
set(FORMATIONS_SANITIZE "" CACHE STRING
    "Sanitizers for every target, as for -fsanitize= (e.g. address,undefined); empty: none")
option(FORMATIONS_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only; implies address,undefined)" OFF)

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
include(FormationsSanitizers)
include(FormationsBullet)
if(NOT TARGET Formations::BulletSingle AND NOT TARGET Formations::BulletDouble)
  message(WARNING "Neither Bullet build found (pkg-config modules bullet and bullet-float64; apt-get install "
                  "libbullet-dev pkg-config): only the core, scenario and render libraries are built")
endif()
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

# Installed shared libraries find each other (and an installed program finds them) relative to
# where they are, whatever prefix `cmake --install --prefix` puts them under.
if(BUILD_SHARED_LIBS AND NOT DEFINED CMAKE_INSTALL_RPATH)
  file(RELATIVE_PATH _formations_bin_to_lib "${CMAKE_INSTALL_FULL_BINDIR}" "${CMAKE_INSTALL_FULL_LIBDIR}")
  set(CMAKE_INSTALL_RPATH "$ORIGIN" "$ORIGIN/${_formations_bin_to_lib}")
endif()

# Warnings for our own targets only. Never installed: libraries link it as
# $<BUILD_INTERFACE:formations_warnings>, so it does not reach the exported package.
add_library(formations_warnings INTERFACE)
target_compile_options(formations_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<$<BOOL:${FORMATIONS_WERROR}>:-Werror>)

add_subdirectory(vehicles)
add_subdirectory(plugin)
# The adapter the demo, formation_check, the soak run and the benchmarks link: the double-precision
# one where bullet-float64 is found, else the single-precision one. Their outputs are the same
# with either (the core decides every pose; tests/demo checks the telemetry byte for byte).
if(TARGET Formations::bullet_double)
  set(FORMATIONS_ADAPTER Formations::bullet_double)
elseif(TARGET Formations::bullet)
  set(FORMATIONS_ADAPTER Formations::bullet)
else()
  set(FORMATIONS_ADAPTER "")
endif()
add_subdirectory(render)

if(PROJECT_IS_TOP_LEVEL AND FORMATIONS_ADAPTER)
  add_subdirectory(demo)
endif()
if(PROJECT_IS_TOP_LEVEL)
  include(CTest)
  if(BUILD_TESTING)
    add_subdirectory(tests)
  endif()
  if(FORMATIONS_FUZZ)
    add_subdirectory(tests/fuzz)
  endif()
  include(FormationsDocs)
endif()

# Installed package: find_package(Formations) gives Formations::core, ::scenario, the adapters
# ::bullet and ::bullet_double that were built, and ::render when it is built. Build-only link
# dependencies must not reach it: the libraries link $<BUILD_INTERFACE:formations_warnings>.
include(CMakePackageConfigHelpers)
install(EXPORT FormationsTargets NAMESPACE Formations::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/Formations)
configure_package_config_file(cmake/FormationsConfig.cmake.in
        "${PROJECT_BINARY_DIR}/FormationsConfig.cmake"
        INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/Formations)
write_basic_package_version_file("${PROJECT_BINARY_DIR}/FormationsConfigVersion.cmake"
        COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/FormationsConfig.cmake"
              "${PROJECT_BINARY_DIR}/FormationsConfigVersion.cmake"
              cmake/FormationsBullet.cmake cmake/FormationsScenarioTest.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/Formations)
