# `docs` target: Doxygen over every public header (<folder>/include/formations/...) with the
# README as main page, HTML into <build>/docs/html. It fails on any Doxygen warning (printed
# on stderr; WARN_AS_ERROR = FAIL_ON_WARNINGS in cmake/Doxyfile.in), so an undocumented public
# member fails it. When Doxygen is found, ctest runs the same build as the test formations_docs
# (label docs), so CI catches such a regression.
find_package(Doxygen QUIET)
set(FORMATIONS_DOCS_DIR "${PROJECT_BINARY_DIR}/docs")
set(FORMATIONS_DOCS_INPUT "")
foreach(dir IN ITEMS vehicles plugin render)
  if(IS_DIRECTORY "${PROJECT_SOURCE_DIR}/${dir}/include")
    list(APPEND FORMATIONS_DOCS_INPUT "${PROJECT_SOURCE_DIR}/${dir}/include")
  endif()
endforeach()
# Doxyfile lists are space separated; quote each entry.
set(FORMATIONS_DOCS_INCLUDE_PATHS "")
foreach(dir IN LISTS FORMATIONS_DOCS_INPUT)
  string(APPEND FORMATIONS_DOCS_INCLUDE_PATHS " \"${dir}\"")
endforeach()
set(FORMATIONS_DOCS_INPUT_FILES "${FORMATIONS_DOCS_INCLUDE_PATHS} \"${PROJECT_SOURCE_DIR}/README.md\"")

if(TARGET Doxygen::doxygen)
  configure_file("${PROJECT_SOURCE_DIR}/cmake/Doxyfile.in" "${FORMATIONS_DOCS_DIR}/Doxyfile" @ONLY)
  add_custom_target(docs
    COMMAND Doxygen::doxygen "${FORMATIONS_DOCS_DIR}/Doxyfile"
    WORKING_DIRECTORY "${FORMATIONS_DOCS_DIR}"
    COMMENT "API documentation: ${FORMATIONS_DOCS_DIR}/html/index.html (warnings fail the target)"
    VERBATIM)
  if(BUILD_TESTING)
    add_test(NAME formations_docs COMMAND Doxygen::doxygen "${FORMATIONS_DOCS_DIR}/Doxyfile"
             WORKING_DIRECTORY "${FORMATIONS_DOCS_DIR}")
    set_tests_properties(formations_docs PROPERTIES LABELS docs TIMEOUT 300)
  endif()
else()
  add_custom_target(docs
    COMMAND "${CMAKE_COMMAND}" -E echo "docs: doxygen not found (apt-get install doxygen), reconfigure after installing it"
    COMMAND "${CMAKE_COMMAND}" -E false
    VERBATIM)
endif()
