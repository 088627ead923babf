find_package(GTest REQUIRED)
include(GoogleTest)

# formations_add_test(NAME SOURCES... LIBS ...): one GoogleTest executable, discovered by ctest.
function(formations_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main formations_warnings)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE FORMATIONS_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

add_subdirectory(vehicles)
add_subdirectory(plugin)
add_subdirectory(demo)
if(TARGET formations_render AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/render/CMakeLists.txt")
  add_subdirectory(render)
endif()
