# cmake -DBUILD_DIR=... -DWORK_DIR=... -DSOURCE_DIR=... [-DCONFIG=...] [-DCXX_COMPILER=...]
#       [-DGENERATOR=...] [-DSANITIZE_FLAGS="-fsanitize=..."] [-DSHARED_FROM=PROJECT_SOURCE]
#       [-DLAUNCHER=ccache] [-DADAPTER=bullet|bullet_double] [-DNO_SCENARIOS=ON] -P run.cmake
# Installs the build in BUILD_DIR into WORK_DIR/prefix, then configures, builds and runs the
# consumer project SOURCE_DIR against that prefix only, with the adapter ADAPTER (default
# bullet_double), then the scenarios project (unless NO_SCENARIOS). Any failing step fails the
# script.
# With SHARED_FROM, BUILD_DIR is first configured and built from that source tree as shared
# libraries (BUILD_SHARED_LIBS=ON, no tests), and the installed prefix is moved to another
# folder before the consumer uses it: the package, the libraries' RPATHs and the render
# library's mesh lookup must all follow the move (the consumer checks the meshes folder).
foreach(var BUILD_DIR WORK_DIR SOURCE_DIR)
  if(NOT ${var})
    message(FATAL_ERROR "run.cmake: -D${var}=... is required")
  endif()
endforeach()
if(NOT CONFIG)
  set(CONFIG RelWithDebInfo)
endif()
set(prefix "${WORK_DIR}/prefix")
set(build "${WORK_DIR}/build")
file(REMOVE_RECURSE "${prefix}" "${build}")

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "cmake_export: ${what} failed (${rc}): ${ARGN}")
  endif()
endfunction()

# The generator and compiler of the calling build, as configure arguments appended to `var`.
function(append_toolchain var)
  set(list ${${var}})
  if(GENERATOR)
    list(APPEND list -G "${GENERATOR}")
  endif()
  if(CXX_COMPILER)
    list(APPEND list "-DCMAKE_CXX_COMPILER=${CXX_COMPILER}")
  endif()
  if(LAUNCHER)
    list(APPEND list "-DCMAKE_CXX_COMPILER_LAUNCHER=${LAUNCHER}")
  endif()
  set(${var} ${list} PARENT_SCOPE)
endfunction()

if(SHARED_FROM)
  set(shared_args -S "${SHARED_FROM}" -B "${BUILD_DIR}" "-DCMAKE_BUILD_TYPE=${CONFIG}" -DBUILD_SHARED_LIBS=ON
      -DBUILD_TESTING=OFF)
  append_toolchain(shared_args)
  run("configure (shared)" "${CMAKE_COMMAND}" ${shared_args})
  cmake_host_system_information(RESULT cores QUERY NUMBER_OF_LOGICAL_CORES)
  run("build (shared)" "${CMAKE_COMMAND}" --build "${BUILD_DIR}" --config "${CONFIG}" -j ${cores})
endif()

run("install" "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${prefix}" --config "${CONFIG}")
set(expect_meshes "")
if(SHARED_FROM)
  # Relocation: the tree is used only from where it was moved to.
  file(REMOVE_RECURSE "${prefix}-moved")
  file(RENAME "${prefix}" "${prefix}-moved")
  set(prefix "${prefix}-moved")
  set(expect_meshes "-DFORMATIONS_EXPECT_MESHES_UNDER=${prefix}")
endif()

set(args -S "${SOURCE_DIR}" -B "${build}" "-DCMAKE_BUILD_TYPE=${CONFIG}"
    "-DCMAKE_PREFIX_PATH=${prefix}"
    # Only the fresh prefix may provide the package.
    -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DCMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY=OFF
    "-DCMAKE_IGNORE_PREFIX_PATH=/usr/local" ${expect_meshes})
if(ADAPTER)
  list(APPEND args "-DFORMATIONS_CONSUMER_ADAPTER=${ADAPTER}")
endif()
append_toolchain(args)
if(SANITIZE_FLAGS)
  # The installed libraries are instrumented: the consumer links the sanitizer runtimes too.
  list(APPEND args "-DCMAKE_CXX_FLAGS=${SANITIZE_FLAGS}" "-DCMAKE_EXE_LINKER_FLAGS=${SANITIZE_FLAGS}")
endif()
run("configure" "${CMAKE_COMMAND}" ${args})

file(STRINGS "${build}/CMakeCache.txt" found REGEX "^Formations_DIR:")
string(FIND "${found}" "${prefix}/" at)
if(NOT at GREATER -1)
  message(FATAL_ERROR "cmake_export: the consumer found the package elsewhere: ${found}")
endif()

run("build" "${CMAKE_COMMAND}" --build "${build}" --config "${CONFIG}")
find_program(consumer formations_consumer PATHS "${build}" "${build}/${CONFIG}" NO_DEFAULT_PATH REQUIRED)
run("run" "${consumer}")

# formations_add_scenario_test from the same prefix: a second user project (scenarios.cmake).
if(NOT NO_SCENARIOS)
  include("${CMAKE_CURRENT_LIST_DIR}/scenarios.cmake")
endif()
