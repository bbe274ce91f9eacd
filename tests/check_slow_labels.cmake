# cmake -DTESTS_DIR=<build>/tests -DSLOW_TESTS=a,b,c -P check_slow_labels.cmake
# Fails when a name in TUBEMPC_SLOW_TESTS (tests/CMakeLists.txt) is no discovered test, so
# that a renamed slow test cannot silently lose its label (ctest ignores unknown names).
file(GLOB discovered "${TESTS_DIR}/*_tests.cmake")
set(text "")
foreach(f IN LISTS discovered)
  file(READ "${f}" t)
  string(APPEND text "${t}")
endforeach()
string(REPLACE "," ";" names "${SLOW_TESTS}")
foreach(name IN LISTS names)
  string(FIND "${text}" "add_test([=[${name}]=]" pos)
  if(pos EQUAL -1)
    message(FATAL_ERROR "slow test ${name} is not a discovered test: update TUBEMPC_SLOW_TESTS")
  endif()
endforeach()
list(LENGTH names n)
message(STATUS "all ${n} slow tests exist")
