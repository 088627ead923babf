find_package(GTest REQUIRED)
include(GoogleTest)

# formations_add_test(NAME SOURCES... LIBS ... [LABELS ...]): one GoogleTest executable,
# discovered by ctest.
function(formations_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main formations_warnings)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE FORMATIONS_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets")
  if(ARG_LABELS)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${ARG_LABELS}/"
                         PROPERTIES TIMEOUT 600 LABELS "${ARG_LABELS}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
endfunction()

add_subdirectory(vehicles)
add_subdirectory(plugin)
add_subdirectory(demo)
if(TARGET formations_render AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/render/CMakeLists.txt")
  add_subdirectory(render)
endif()

# The installed package: installs this build into a prefix under the build tree, then
# configures, builds and runs the consumer project tests/cmake_export against it.
string(REPLACE ";" " " _formations_export_flags "${FORMATIONS_SANITIZE_FLAGS}")
add_test(NAME formations_cmake_export
  COMMAND "${CMAKE_COMMAND}"
    "-DBUILD_DIR=${PROJECT_BINARY_DIR}" "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/cmake_export"
    "-DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/cmake_export" "-DCONFIG=$<CONFIG>"
    "-DCXX_COMPILER=${CMAKE_CXX_COMPILER}" "-DGENERATOR=${CMAKE_GENERATOR}"
    "-DSANITIZE_FLAGS=${_formations_export_flags}"
    -P "${CMAKE_CURRENT_SOURCE_DIR}/cmake_export/run.cmake")
set_tests_properties(formations_cmake_export PROPERTIES TIMEOUT 300 LABELS package)
# The same consumer against a shared build of the project, installed and then moved elsewhere
# (a relocatable package). Builds the libraries once more, so not under sanitizers.
if(NOT FORMATIONS_SANITIZE AND NOT BUILD_SHARED_LIBS)
  add_test(NAME formations_cmake_export_shared_moved
    COMMAND "${CMAKE_COMMAND}"
      "-DBUILD_DIR=${CMAKE_CURRENT_BINARY_DIR}/cmake_export_shared/project"
      "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/cmake_export_shared" "-DSHARED_FROM=${PROJECT_SOURCE_DIR}"
      "-DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/cmake_export" "-DCONFIG=$<CONFIG>"
      "-DCXX_COMPILER=${CMAKE_CXX_COMPILER}" "-DGENERATOR=${CMAKE_GENERATOR}"
      "-DLAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}"
      -P "${CMAKE_CURRENT_SOURCE_DIR}/cmake_export/run.cmake")
  set_tests_properties(formations_cmake_export_shared_moved PROPERTIES TIMEOUT 1500 LABELS package)
endif()
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/CMakeLists.txt")
  add_subdirectory(benchmarks)
endif()
