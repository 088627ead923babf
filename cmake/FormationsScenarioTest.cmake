# formations_add_scenario_test(NAME <name> SCENARIO <file>
#     [NO_CONTACTS] [FORMATION_BY <s>] [MAX_STATIC_ERROR <m>] [MAX_SWITCH_ERROR <m>]
#     [GOLDEN <file>] [LABELS <label>...] [TIMEOUT <s>] [ARGS <formation_check argument>...])
#
# Registers the ctest case <name>: Formations::formation_check runs SCENARIO headless and fails,
# with one line per failure naming the vehicle, the time and the value, when
#   - a follower control leaves its vehicle's limits (always checked; exit 4);
#   - NO_CONTACTS: any two vehicle bodies overlap (exit 3);
#   - FORMATION_BY s: some follower is not static in its slot from t <= s on (exit 5);
#   - MAX_STATIC_ERROR / MAX_SWITCH_ERROR m: a follower's position error while static /
#     switching exceeds m metres (exit 6);
#   - GOLDEN file: the telemetry's hashes differ from the golden file's (exit 7).
# Relative SCENARIO and GOLDEN paths are taken from the calling CMakeLists.txt's folder. The
# run's telemetry.csv, events.csv and summary.json stay in <build>/formations_scenario_tests/<name>/. The
# case carries the label `formations_scenario` besides LABELS. ARGS go to formation_check as
# they are (e.g. --threads 1).
#
# With GOLDEN, the target write_golden_<name> (and formations_write_goldens, for every such
# case) writes the golden file from a run of this build:
#   cmake --build <build> --target formations_write_goldens
#
# The checker is the imported executable Formations::formation_check of the installed package
# (found relative to this file, so a moved prefix works) or, inside the Formations build, the
# formation_check target itself.
function(formations_add_scenario_test)
  cmake_parse_arguments(PARSE_ARGV 0 ARG "NO_CONTACTS"
                        "NAME;SCENARIO;FORMATION_BY;MAX_STATIC_ERROR;MAX_SWITCH_ERROR;GOLDEN;TIMEOUT" "LABELS;ARGS")
  set(_fst_usage "formations_add_scenario_test(NAME <name> SCENARIO <file> [NO_CONTACTS] [FORMATION_BY <s>] "
                 "[MAX_STATIC_ERROR <m>] [MAX_SWITCH_ERROR <m>] [GOLDEN <file>] [LABELS ...] [TIMEOUT <s>] [ARGS ...])")
  string(JOIN "" _fst_usage ${_fst_usage})
  if(ARG_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "formations_add_scenario_test: unknown arguments '${ARG_UNPARSED_ARGUMENTS}'; usage: ${_fst_usage}")
  endif()
  foreach(_fst_kw IN LISTS ARG_KEYWORDS_MISSING_VALUES)
    message(FATAL_ERROR "formations_add_scenario_test(${ARG_NAME}): ${_fst_kw} needs a value; usage: ${_fst_usage}")
  endforeach()
  foreach(_fst_kw NAME SCENARIO)
    if(NOT DEFINED ARG_${_fst_kw})
      message(FATAL_ERROR "formations_add_scenario_test: ${_fst_kw} is required; usage: ${_fst_usage}")
    endif()
  endforeach()
  if(NOT TARGET Formations::formation_check)
    message(FATAL_ERROR "formations_add_scenario_test(${ARG_NAME}): the target Formations::formation_check does not exist "
                        "(the Formations package was built without its demo programs, or find_package(Formations) "
                        "was not called)")
  endif()

  get_filename_component(_fst_scenario "${ARG_SCENARIO}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
  if(NOT EXISTS "${_fst_scenario}")
    message(FATAL_ERROR "formations_add_scenario_test(${ARG_NAME}): SCENARIO ${_fst_scenario} does not exist")
  endif()
  set(_fst_args "${_fst_scenario}" --out "${CMAKE_CURRENT_BINARY_DIR}/formations_scenario_tests/${ARG_NAME}")
  if(ARG_NO_CONTACTS)
    list(APPEND _fst_args --no-contacts)
  endif()
  # Numbers are checked here too, so that a typo fails the configure step, not the test.
  set(_fst_number "^([0-9]+\\.?[0-9]*|\\.[0-9]+)([eE][-+]?[0-9]+)?$")
  foreach(_fst_pair "FORMATION_BY;--formation-by" "MAX_STATIC_ERROR;--max-static-error" "MAX_SWITCH_ERROR;--max-switch-error")
    list(GET _fst_pair 0 _fst_kw)
    list(GET _fst_pair 1 _fst_flag)
    if(DEFINED ARG_${_fst_kw})
      if(NOT ARG_${_fst_kw} MATCHES "${_fst_number}")
        message(FATAL_ERROR "formations_add_scenario_test(${ARG_NAME}): ${_fst_kw} must be a number >= 0 "
                            "(seconds or metres, e.g. 12.5 or 1e-6), got '${ARG_${_fst_kw}}'")
      endif()
      list(APPEND _fst_args ${_fst_flag} "${ARG_${_fst_kw}}")
    endif()
  endforeach()
  if(DEFINED ARG_GOLDEN)
    get_filename_component(_fst_golden "${ARG_GOLDEN}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
    list(APPEND _fst_args --golden "${_fst_golden}")
  endif()

  # Inside the Formations build the name is an ALIAS; commands take the real target.
  get_target_property(_fst_checker Formations::formation_check ALIASED_TARGET)
  if(NOT _fst_checker)
    set(_fst_checker Formations::formation_check)
  endif()
  add_test(NAME "${ARG_NAME}" COMMAND ${_fst_checker} ${_fst_args} ${ARG_ARGS})
  set(_fst_labels formations_scenario ${ARG_LABELS})
  set_tests_properties("${ARG_NAME}" PROPERTIES LABELS "${_fst_labels}")
  if(DEFINED ARG_TIMEOUT)
    set_tests_properties("${ARG_NAME}" PROPERTIES TIMEOUT "${ARG_TIMEOUT}")
  endif()

  if(DEFINED ARG_GOLDEN)
    string(MAKE_C_IDENTIFIER "${ARG_NAME}" _fst_id)
    add_custom_target(write_golden_${_fst_id}
      COMMAND ${_fst_checker} "${_fst_scenario}" --write-golden "${_fst_golden}" ${ARG_ARGS}
      COMMENT "formation_check: writing the golden ${_fst_golden} of ${ARG_NAME}"
      VERBATIM)
    if(NOT TARGET formations_write_goldens)
      add_custom_target(formations_write_goldens)
    endif()
    add_dependencies(formations_write_goldens write_golden_${_fst_id})
  endif()
endfunction()
