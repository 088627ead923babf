# Included by run.cmake after the consumer ran (it provides `prefix`, WORK_DIR, CONFIG, run() and
# append_toolchain()): configures the user project scenarios/ against the same installed prefix,
# which registers its scenes with formations_add_scenario_test, then checks through ctest that
#   - every case is registered and runs the checker installed under the prefix;
#   - the `expect_pass` cases pass;
#   - each `expect_fail` case fails, ctest's output names its cause, and the checker's exit code
#     is the documented one for that cause.
set(scenes_build "${WORK_DIR}/scenarios-build")
file(REMOVE_RECURSE "${scenes_build}")
set(scenes_common "-DCMAKE_BUILD_TYPE=${CONFIG}" "-DCMAKE_PREFIX_PATH=${prefix}" -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
    -DCMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY=OFF "-DCMAKE_IGNORE_PREFIX_PATH=/usr/local")
append_toolchain(scenes_common)
run("configure (scenarios)" "${CMAKE_COMMAND}" -S "${CMAKE_CURRENT_LIST_DIR}/scenarios" -B "${scenes_build}" ${scenes_common})
file(STRINGS "${scenes_build}/CMakeCache.txt" found REGEX "^Formations_DIR:")
string(FIND "${found}" "${prefix}/" at)
if(NOT at GREATER -1)
  message(FATAL_ERROR "cmake_export (scenarios): the package was found elsewhere: ${found}")
endif()

# name@@exit code@@a regular expression the output must match.
set(expect_fail
  "crossing_contact@@3@@FAIL contact: f0 and f1 at t = [0-9.e+-]+ s: bodies overlap"
  "vee_acquire_late@@5@@FAIL formation: f[0-9]+ at t = [0-9.e+-]+ s: static in its slot only from t = [0-9.e+-]+ s, required from t = 3 s"
  "vee_acquire_limits@@4@@FAIL limit: f[0-9]+ at t = [0-9.e+-]+ s: (u|K) = .*limits scaled by --debug-limits-scale 0.1"
  "vee_to_line_switch_error@@6@@FAIL switch error: f[0-9]+ at t = [0-9.e+-]+ s: err_pos [0-9.e+-]+ m while switching, above the bound 1e-09 m"
  "straight_line_changed@@7@@FAIL golden: leader at t = [0-9.e+-]+ s: telemetry rows first differ in steps")
set(expect_pass vee_acquire vee_to_line straight_line_golden)

# Registration: every case, with the checker from the prefix.
execute_process(COMMAND "${CMAKE_CTEST_COMMAND}" --show-only=json-v1 WORKING_DIRECTORY "${scenes_build}"
                OUTPUT_VARIABLE listing RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake_export (scenarios): ctest --show-only failed (${rc})")
endif()
string(JSON count LENGTH "${listing}" tests)
set(registered "")
math(EXPR last "${count} - 1")
foreach(k RANGE ${last})
  string(JSON name GET "${listing}" tests ${k} name)
  string(JSON exe GET "${listing}" tests ${k} command 0)
  string(FIND "${exe}" "${prefix}/" at)
  if(NOT at EQUAL 0)
    message(FATAL_ERROR "cmake_export (scenarios): ${name} runs ${exe}, not the checker installed in ${prefix}")
  endif()
  string(JSON argc LENGTH "${listing}" tests ${k} command)
  set(command "")
  math(EXPR argl "${argc} - 1")
  foreach(a RANGE ${argl})
    string(JSON arg GET "${listing}" tests ${k} command ${a})
    list(APPEND command "${arg}")
  endforeach()
  set(command_${name} "${command}")
  list(APPEND registered "${name}")
endforeach()
foreach(entry IN LISTS expect_fail)
  string(REPLACE "@@" ";" fields "${entry}")
  list(GET fields 0 name)
  list(APPEND wanted "${name}")
endforeach()
list(APPEND wanted ${expect_pass})
foreach(name IN LISTS wanted)
  list(FIND registered "${name}" found_at)
  if(found_at EQUAL -1)
    message(FATAL_ERROR "cmake_export (scenarios): ${name} is not registered (registered: ${registered})")
  endif()
endforeach()

run("ctest (expect_pass)" "${CMAKE_CTEST_COMMAND}" --test-dir "${scenes_build}" -L expect_pass --output-on-failure)

foreach(entry IN LISTS expect_fail)
  string(REPLACE "@@" ";" fields "${entry}")
  list(GET fields 0 name)
  list(GET fields 1 code)
  list(GET fields 2 pattern)
  # Through ctest, as a user's CI runs it: the case fails and its output names the cause.
  execute_process(COMMAND "${CMAKE_CTEST_COMMAND}" --test-dir "${scenes_build}" -R "^${name}$" --output-on-failure
                  OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
  if(rc EQUAL 0)
    message(FATAL_ERROR "cmake_export (scenarios): ${name} passed but must fail:\n${out}${err}")
  endif()
  if(NOT out MATCHES "${pattern}")
    message(FATAL_ERROR "cmake_export (scenarios): ${name} failed without the line '${pattern}':\n${out}${err}")
  endif()
  if(NOT out MATCHES "FAIL [^:\n]+: exit ${code} ")
    message(FATAL_ERROR "cmake_export (scenarios): ${name}: the checker's verdict does not say exit ${code}:\n${out}")
  endif()
  # The exit status itself, from the registered command.
  execute_process(COMMAND ${command_${name}} OUTPUT_QUIET ERROR_QUIET RESULT_VARIABLE rc)
  if(NOT rc EQUAL code)
    message(FATAL_ERROR "cmake_export (scenarios): ${name} exited with ${rc}, expected ${code}")
  endif()
  message(STATUS "cmake_export (scenarios): ${name} fails as it must (exit ${code})")
endforeach()

# A typo in a bound fails the configure step, naming the argument and what would be valid.
set(bad_source "${WORK_DIR}/scenarios-bad")
file(REMOVE_RECURSE "${bad_source}" "${bad_source}-build")
file(MAKE_DIRECTORY "${bad_source}")
file(WRITE "${bad_source}/CMakeLists.txt"
  "cmake_minimum_required(VERSION 3.25)\nproject(Bad LANGUAGES CXX)\nfind_package(Formations 0.1 REQUIRED)\n"
  "enable_testing()\nformations_add_scenario_test(NAME typo SCENARIO \"${CMAKE_CURRENT_LIST_DIR}/scenarios/vee_acquire.json\" "
  "FORMATION_BY 12s)\n")
execute_process(COMMAND "${CMAKE_COMMAND}" -S "${bad_source}" -B "${bad_source}-build" ${scenes_common}
                OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
if(rc EQUAL 0 OR NOT err MATCHES "formations_add_scenario_test\\(typo\\): FORMATION_BY must be a number >= 0")
  message(FATAL_ERROR "cmake_export (scenarios): FORMATION_BY 12s was not refused at configure time (${rc}):\n${err}")
endif()
message(STATUS "cmake_export (scenarios): FORMATION_BY 12s refused at configure time")
