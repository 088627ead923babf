find_package(GTest REQUIRED)
include(GoogleTest)

# formations_add_test(NAME SOURCES... LIBS ... [LABELS ...] [PREFIX p]): one GoogleTest
# executable, discovered by ctest (test names prefixed by "p/", else by "LABELS/" if given).
function(formations_add_test name)
  cmake_parse_arguments(ARG "" "PREFIX" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main formations_warnings)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE FORMATIONS_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets")
  if(ARG_PREFIX)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${ARG_PREFIX}/"
                         PROPERTIES TIMEOUT 600 LABELS "${ARG_PREFIX};${ARG_LABELS}")
  elseif(ARG_LABELS)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${ARG_LABELS}/"
                         PROPERTIES TIMEOUT 600 LABELS "${ARG_LABELS}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
endfunction()

# formations_add_adapter_test(NAME SOURCES... [LIBS ...]): the same test sources built once per
# Bullet adapter: NAME against Formations::bullet_double, NAME_float against Formations::bullet
# (its test names prefixed "float/", label float).
function(formations_add_adapter_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  if(TARGET Formations::bullet_double)
    formations_add_test(${name} SOURCES ${ARG_SOURCES} LIBS Formations::bullet_double ${ARG_LIBS})
  endif()
  if(TARGET Formations::bullet)
    formations_add_test(${name}_float SOURCES ${ARG_SOURCES} LIBS Formations::bullet ${ARG_LIBS} PREFIX float)
  endif()
endfunction()

add_subdirectory(vehicles)
add_subdirectory(plugin)
if(FORMATIONS_ADAPTER)
  add_subdirectory(demo)
endif()
if(TARGET formations_render)
  add_subdirectory(render)
endif()

# The installed package: installs this build into a prefix under the build tree, then
# configures, builds and runs the consumer project tests/cmake_export against it.
if(NOT FORMATIONS_ADAPTER)
  return()
endif()
string(REPLACE "Formations::" "" _formations_default_adapter "${FORMATIONS_ADAPTER}")
string(REPLACE ";" " " _formations_export_flags "${FORMATIONS_SANITIZE_FLAGS}")
add_test(NAME formations_cmake_export
  COMMAND "${CMAKE_COMMAND}"
    "-DBUILD_DIR=${PROJECT_BINARY_DIR}" "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/cmake_export"
    "-DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/cmake_export" "-DCONFIG=$<CONFIG>"
    "-DCXX_COMPILER=${CMAKE_CXX_COMPILER}" "-DGENERATOR=${CMAKE_GENERATOR}"
    "-DSANITIZE_FLAGS=${_formations_export_flags}" "-DADAPTER=${_formations_default_adapter}"
    -P "${CMAKE_CURRENT_SOURCE_DIR}/cmake_export/run.cmake")
set_tests_properties(formations_cmake_export PROPERTIES TIMEOUT 300 LABELS package)
# The consumer once more with the single-precision adapter and find_package(Bullet), when the
# default one is the double-precision adapter (the scenarios project is not run twice).
if(TARGET Formations::bullet AND TARGET Formations::bullet_double)
  add_test(NAME formations_cmake_export_float
    COMMAND "${CMAKE_COMMAND}"
      "-DBUILD_DIR=${PROJECT_BINARY_DIR}" "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/cmake_export_float"
      "-DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/cmake_export" "-DCONFIG=$<CONFIG>"
      "-DCXX_COMPILER=${CMAKE_CXX_COMPILER}" "-DGENERATOR=${CMAKE_GENERATOR}"
      "-DSANITIZE_FLAGS=${_formations_export_flags}" -DADAPTER=bullet -DNO_SCENARIOS=ON
      -P "${CMAKE_CURRENT_SOURCE_DIR}/cmake_export/run.cmake")
  set_tests_properties(formations_cmake_export_float PROPERTIES TIMEOUT 300 LABELS package)
endif()
# Programs that mix Bullet precisions (tests/cmake_export/mixed): each must fail to build with a
# message naming the precision.
set(_formations_installed_adapters "")
foreach(_adapter IN ITEMS bullet bullet_double)
  if(TARGET Formations::${_adapter})
    list(APPEND _formations_installed_adapters ${_adapter})
  endif()
endforeach()
string(REPLACE ";" "," _formations_adapters_arg "${_formations_installed_adapters}")
add_test(NAME formations_bullet_mixed
  COMMAND "${CMAKE_COMMAND}"
    "-DBUILD_DIR=${PROJECT_BINARY_DIR}" "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/bullet_mixed"
    "-DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/cmake_export/mixed" "-DCONFIG=$<CONFIG>"
    "-DCXX_COMPILER=${CMAKE_CXX_COMPILER}" "-DGENERATOR=${CMAKE_GENERATOR}"
    "-DADAPTERS=${_formations_adapters_arg}"
    -P "${CMAKE_CURRENT_SOURCE_DIR}/cmake_export/mixed.cmake")
set_tests_properties(formations_bullet_mixed PROPERTIES TIMEOUT 300 LABELS package)
# The same consumer against a shared build of the project, installed and then moved elsewhere
# (a relocatable package). Builds the libraries once more, so not under sanitizers.
if(NOT FORMATIONS_SANITIZE AND NOT BUILD_SHARED_LIBS)
  add_test(NAME formations_cmake_export_shared_moved
    COMMAND "${CMAKE_COMMAND}"
      "-DBUILD_DIR=${CMAKE_CURRENT_BINARY_DIR}/cmake_export_shared/project"
      "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/cmake_export_shared" "-DSHARED_FROM=${PROJECT_SOURCE_DIR}"
      "-DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/cmake_export" "-DCONFIG=$<CONFIG>"
      "-DCXX_COMPILER=${CMAKE_CXX_COMPILER}" "-DGENERATOR=${CMAKE_GENERATOR}"
      "-DLAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}" "-DADAPTER=${_formations_default_adapter}"
      -P "${CMAKE_CURRENT_SOURCE_DIR}/cmake_export/run.cmake")
  set_tests_properties(formations_cmake_export_shared_moved PROPERTIES TIMEOUT 1500 LABELS package)
endif()
add_subdirectory(benchmarks)
