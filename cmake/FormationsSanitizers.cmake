# FORMATIONS_SANITIZE (e.g. address,undefined) instruments every target of this build, tests
# and demo included; FORMATIONS_FUZZ (clang only) adds libFuzzer coverage instrumentation and
# implies address,undefined. Any sanitizer report ends the process (no recovery), so a test
# that triggers one fails. FORMATIONS_SANITIZE_FLAGS keeps the flags for the consumer project
# built by the package test (tests/cmake_export), which links our instrumented libraries.
set(FORMATIONS_SANITIZE_FLAGS "")
set(_formations_sanitize "${FORMATIONS_SANITIZE}")
if(FORMATIONS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "FORMATIONS_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  if(NOT _formations_sanitize)
    set(_formations_sanitize address,undefined)
  endif()
endif()
if(_formations_sanitize)
  set(FORMATIONS_SANITIZE_FLAGS -fsanitize=${_formations_sanitize} -fno-sanitize-recover=all
                                -fno-omit-frame-pointer)
  add_compile_options(${FORMATIONS_SANITIZE_FLAGS})
  add_link_options(${FORMATIONS_SANITIZE_FLAGS})
  # Bounds-checked standard containers as well (no ABI change, unlike _GLIBCXX_DEBUG).
  add_compile_definitions(_GLIBCXX_ASSERTIONS)
endif()
if(FORMATIONS_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
unset(_formations_sanitize)
