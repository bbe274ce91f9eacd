# cmake -DSOURCE_DIR=<src> -DWORK_DIR=<dir> -DCXX=<compiler> -P check_program_target.cmake
# `cmake --build DIR --target tubempc` must build the program (the target is tubempc_app, its
# file `tubempc`) with both generators: configures the project with each (no tests, bench or
# Python module: only the targets are looked at) and asks the build tool for the name.
file(REMOVE_RECURSE "${WORK_DIR}")
set(generators "Unix Makefiles")
find_program(NINJA ninja)
if(NINJA)
  list(APPEND generators Ninja)
endif()
foreach(generator IN LISTS generators)
  string(REPLACE " " "_" dir "${WORK_DIR}/${generator}")
  execute_process(
    COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${dir} -G ${generator}
            -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_BUILD_TYPE=Release -DTUBEMPC_BUILD_TESTS=OFF
            -DTUBEMPC_BUILD_BENCH=OFF -DTUBEMPC_BUILD_PYTHON=OFF
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${generator}: configuring failed:\n${out}")
  endif()
  if(generator STREQUAL "Ninja")
    # A file that a rule builds is a target of its own in Ninja.
    execute_process(COMMAND ${NINJA} -C ${dir} -t query tubempc RESULT_VARIABLE rc
                    OUTPUT_VARIABLE out ERROR_VARIABLE out)
    set(builds_program FALSE)
    if(rc EQUAL 0 AND out MATCHES "CMakeFiles/tubempc_app.dir/apps/tubempc.cpp.o")
      set(builds_program TRUE)
    endif()
  else()
    execute_process(COMMAND ${CMAKE_COMMAND} --build ${dir} --target help RESULT_VARIABLE rc
                    OUTPUT_VARIABLE out ERROR_VARIABLE out)
    # Listed, and made after the program.
    file(READ ${dir}/CMakeFiles/Makefile2 rules)
    set(builds_program FALSE)
    if(rc EQUAL 0 AND out MATCHES "\\.\\.\\. tubempc\n"
       AND rules MATCHES "CMakeFiles/tubempc.dir/all: CMakeFiles/tubempc_app.dir/all")
      set(builds_program TRUE)
    endif()
  endif()
  if(NOT builds_program)
    message(FATAL_ERROR "${generator}: no target `tubempc` that builds the program (the "
                        "targets: cmake --build ${dir} --target help)")
  endif()
  message(STATUS "${generator}: --target tubempc builds the program")
endforeach()
file(REMOVE_RECURSE "${WORK_DIR}")
