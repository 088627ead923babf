# cmake -DBUILD_DIR=... -DWORK_DIR=... -DSOURCE_DIR=.../mixed -DADAPTERS=bullet,bullet_double
#       [-DCONFIG=...] [-DCXX_COMPILER=...] [-DGENERATOR=...] -P mixed.cmake
# Installs the build in BUILD_DIR into WORK_DIR/prefix, then configures and builds the project
# SOURCE_DIR once per way of mixing Bullet precisions that the installed adapters allow, and
# checks that each fails (at configure, generate or compile time) with a message naming the
# precision. Any other outcome fails the script.
cmake_policy(VERSION 3.25)
foreach(var BUILD_DIR WORK_DIR SOURCE_DIR)
  if(NOT ${var})
    message(FATAL_ERROR "mixed.cmake: -D${var}=... is required")
  endif()
endforeach()
if(NOT CONFIG)
  set(CONFIG RelWithDebInfo)
endif()
string(REPLACE "," ";" ADAPTERS "${ADAPTERS}")
set(prefix "${WORK_DIR}/prefix")
file(REMOVE_RECURSE "${prefix}")
execute_process(COMMAND "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${prefix}" --config "${CONFIG}"
                OUTPUT_QUIET RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "mixed.cmake: install failed (${rc})")
endif()

# way@@adapters it needs@@a regular expression the failing build's output must match.
set(cases
  "double_adapter_default_bullet@@bullet_double@@Formations::bullet_double is the double-precision adapter[^\n]*single-precision Bullet libraries"
  "single_adapter_float64_bullet@@bullet@@Formations::bullet is the single-precision adapter[^\n]*compiled with double-precision Bullet"
  "single_adapter_float64_libraries@@bullet@@Formations::bullet is the single-precision adapter[^\n]*double-precision Bullet libraries"
  "both_adapters@@bullet bullet_double@@FORMATIONS_BULLET_PRECISION[^\n]*(\n[^\n]*)*Formations::bullet")
set(ran 0)
foreach(entry IN LISTS cases)
  string(REPLACE "@@" ";" fields "${entry}")
  list(GET fields 0 name)
  list(GET fields 1 needs)
  list(GET fields 2 pattern)
  separate_arguments(needs)
  set(skip FALSE)
  foreach(adapter IN LISTS needs)
    if(NOT adapter IN_LIST ADAPTERS)
      set(skip TRUE)
    endif()
  endforeach()
  if(skip)
    message(STATUS "mixed.cmake: ${name} skipped (needs ${needs}; installed: ${ADAPTERS})")
    continue()
  endif()
  set(build "${WORK_DIR}/${name}")
  file(REMOVE_RECURSE "${build}")
  set(args -S "${SOURCE_DIR}" -B "${build}" "-DMIX=${name}" "-DCMAKE_BUILD_TYPE=${CONFIG}" "-DCMAKE_PREFIX_PATH=${prefix}"
      -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DCMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY=OFF "-DCMAKE_IGNORE_PREFIX_PATH=/usr/local")
  if(GENERATOR)
    list(APPEND args -G "${GENERATOR}")
  endif()
  if(CXX_COMPILER)
    list(APPEND args "-DCMAKE_CXX_COMPILER=${CXX_COMPILER}")
  endif()
  execute_process(COMMAND "${CMAKE_COMMAND}" ${args} OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
  set(step configure)
  if(rc EQUAL 0)
    set(step build)
    execute_process(COMMAND "${CMAKE_COMMAND}" --build "${build}" --config "${CONFIG}"
                    OUTPUT_VARIABLE out2 ERROR_VARIABLE err2 RESULT_VARIABLE rc)
    string(APPEND out "${out2}")
    string(APPEND err "${err2}")
  endif()
  if(rc EQUAL 0)
    message(FATAL_ERROR "mixed.cmake: ${name} built, but mixing precisions must fail to build:\n${out}${err}")
  endif()
  if(NOT "${out}${err}" MATCHES "${pattern}")
    message(FATAL_ERROR "mixed.cmake: ${name} failed at ${step} without naming the precision "
                        "('${pattern}'):\n${out}${err}")
  endif()
  message(STATUS "mixed.cmake: ${name} fails at ${step}, naming the precision")
  math(EXPR ran "${ran} + 1")
endforeach()
if(ran EQUAL 0)
  message(FATAL_ERROR "mixed.cmake: no case could run (installed adapters: ${ADAPTERS})")
endif()
