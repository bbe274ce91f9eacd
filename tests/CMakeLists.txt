find_package(GTest REQUIRED)
include(GoogleTest)

# The allocation counter and its own test, compiled once and linked into every test executable
# (an object library: a static one would drop the test's registration).
add_library(tubempc_alloc_counter OBJECT alloc_counter.cpp alloc_counter_test.cpp)
target_link_libraries(tubempc_alloc_counter PRIVATE tubempc_core tubempc_warnings GTest::gtest)

# What a folder's tests link: the layer they test. The core's, the integrator's and the QP's
# tests (on small problems of their own) need the core alone, the commands' (app, report) and the
# every-model tests (models) the command layer; the rest test the library on the quadrotor's
# fixtures (tubempc_test_support, over tubempc::scenario).
set(TEST_LINK_core tubempc_core)
set(TEST_LINK_integrator tubempc_core)
set(TEST_LINK_qp tubempc_core)
set(TEST_LINK_app tubempc_commands)
set(TEST_LINK_report tubempc_commands)
set(TEST_LINK_models tubempc_commands)

# One test executable per folder (tests/<folder>/*_test.cpp -> test_<folder>): the folders
# mirror include/tubempc/, and one binary per folder keeps link times sane on 2 cores.
file(GLOB TEST_DIRS LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS *)
foreach(dir ${TEST_DIRS})
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${dir})
    file(GLOB srcs CONFIGURE_DEPENDS ${dir}/*_test.cpp)
    if(srcs)
      add_executable(test_${dir} ${srcs} $<TARGET_OBJECTS:tubempc_alloc_counter>)
      # The allocation counter (alloc_counter.hpp) sees the C allocator through the linker.
      target_link_options(test_${dir} PRIVATE
        -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free
        -Wl,--wrap=aligned_alloc,--wrap=posix_memalign)
      set(layer tubempc_test_support)
      if(DEFINED TEST_LINK_${dir})
        set(layer ${TEST_LINK_${dir}})
      endif()
      target_link_libraries(test_${dir} PRIVATE ${layer} tubempc_warnings GTest::gtest GTest::gtest_main
                                                nlohmann_json::nlohmann_json)
      if(TARGET PkgConfig::IPOPT)
        # Also for the binaries that link the core alone (the QP's test against Ipopt).
        target_link_libraries(test_${dir} PRIVATE PkgConfig::IPOPT)
        target_compile_definitions(test_${dir} PRIVATE TUBEMPC_HAVE_IPOPT=1)
      endif()
      target_include_directories(test_${dir} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
      target_compile_definitions(test_${dir} PRIVATE
        TUBEMPC_APP_PATH="$<TARGET_FILE:tubempc_app>"
        TUBEMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
      add_dependencies(test_${dir} tubempc_app)
      # The real-time tests run a fast loop on a core of its own: they run alone (RUN_SERIAL).
      set(serial FALSE)
      if(dir STREQUAL "realtime")
        set(serial TRUE)
      endif()
      gtest_discover_tests(test_${dir} DISCOVERY_TIMEOUT 60
                           PROPERTIES TIMEOUT 1200 RUN_SERIAL ${serial})
    endif()
  endif()
endforeach()

# Slow tests, labelled `slow` so that the sanitizer pass of .ci/run skips them
# (`scripts/test.sh --sanitize --fast`, i.e. `ctest -LE slow`); the Release pass and the README's
# `bash scripts/test.sh` run every test. Chosen by ctest's per-test times with -j2 on 2 cores
# (Release; ASan + UBSan, where they are 30x slower): Monte Carlo and optimisation runs whose
# code faster tests exercise too. RunCommand.WritesTheDocumentedSummaryCsvsAndReport (1.6 s,
# ASan 48 s) and RealtimeCommand.BadInputExitsWithStatus2 and the Realtime.* loop tests stay:
# they are the sanitizers' run of the `run` and `realtime` commands. The names are matched after
# gtest discovery by an include file that ctest reads last; SlowLabelsNameExistingTests
# (check_slow_labels.cmake) fails when a name goes stale.
set(TUBEMPC_SLOW_TESTS                                                    # Release, ASan
    ValidateCommand.TubeSqpAgreesWithIpopt                                # 10.6 s, 329 s
    ValidateCommand.EveryModelsShippedProblemsAgreeWithIpopt              # 2.7 s, 31 s
    RunCommand.DefaultScenarioTubeKeepsTheWallAndCertaintyEquivalentCrossesIt  # 3.7 s, 177 s
    RunCommand.EveryModelRunsFromItsScenarioFile                          # 3 s
    ModelCommands.InvariantAndTubeCheckRunOnEveryModelsScenario           # 4 s
    DenseQpIpopt.AgreesWithIpoptOnRandomQps                               # 1.1 s
    TubeCheck.DefaultBounderTubeHoldsFor201Runs                           # 1.1 s, 83 s
    TubeCheck.DisturbancesBeyondTheDesignSetBreakTheTube                  # 0.6 s, 28 s
    ClosedLoop.DefaultScenarioHasADelayAndEveryTubeHoldsTheStateAtHandover  # 6 s
    ClosedLoop.FrozenHighLevelRunsOnTheBackupTailUntilItEnds             # 8 s
    ClosedLoop.LongRunsStayCertifiedAtHover                              # 6 s
    ModelsTubeCheck.CstrHeuristicTubeHoldsUnderEveryDisturbanceKind     # 2 s
    ZeroOrder.ClosedLoopWithDelayKeepsTheWallAndItsTubes                 # 5.6 s
    RunCommand.ZeroOrderModeWritesItsOwnBlock                            # 2.8 s
    ShardMerge.MergedShardsEqualTheUnsplitRun                            # 3 s
    ShardMerge.AShardsFileDoesNotGrowWithItsRuns                         # 4 s
    PendulumCampaign.CountsAreTheRunsSumsAndPercentilesWithinTheSketchError  # 3 s
    PendulumCampaign.ShardsMergedAndOneWorkerGiveTheWholeDigest          # 3 s
    # The scenario doctor: each starts controllers and runs closed loops (seconds in Release).
    Doctor.SaysOkOnEveryShippedScenario                                  # 30 s
    Doctor.PredictsATooLargeDisturbanceAndTheLargestThatWorks            # 2 s
    Doctor.PredictsADelayBelowTheLatencyAndRealtimeThenPublishesNothing  # 3 s
    Doctor.PredictsABackupSetNoTubeReaches                               # 3 s
    Doctor.AStartThatOnlyTheSetBlocksIsNotBlamedOnW                      # 1 s
    Doctor.AStartTubeOfTheWrongSizeIsNamedWithTheEpsThatStarts           # 2 s
    ShardMerge.MergedShardsReportTheUnsplitRunsFirstEvents               # 1 s
    # Wall-clock runs of `tubempc realtime`: under the sanitizers the 20 us fast loop cannot
    # keep its period, and a starved fast loop really does let the plant leave its tube.
    RealtimeCommand.TubeHoldsThePlantUnderLoadWithUniformAndAdversarialDisturbances  # 41 s
    RealtimeCommand.TheNormalSchedulerIsReportedWhenAskedFor            # 1 s
    RealtimeCommand.DisturbancesFarOutsideWAreCountedAndFailTheRun      # 2 s
    RealtimeCommand.EveryModelHoldsItsTubeInRealTime)                    # 16 s
set(slow_labels ${CMAKE_CURRENT_BINARY_DIR}/slow_labels.cmake)
file(WRITE ${slow_labels} "set_tests_properties(${TUBEMPC_SLOW_TESTS} PROPERTIES LABELS slow)\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${slow_labels})
string(REPLACE ";" "," slow_csv "${TUBEMPC_SLOW_TESTS}")
add_test(NAME SlowLabelsNameExistingTests
         COMMAND ${CMAKE_COMMAND} -DTESTS_DIR=${CMAKE_CURRENT_BINARY_DIR} -DSLOW_TESTS=${slow_csv}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_slow_labels.cmake)

# `cmake --build DIR --target tubempc` builds the program with Make and with Ninja (the target
# is tubempc_app; docs/tutorial.md names both).
add_test(NAME BuildTargets.TubempcBuildsTheProgram
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/program_target -DCXX=${CMAKE_CXX_COMPILER}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_program_target.cmake)

# The instruction-count regression guard (tests/perf, docs/performance.md "Instruction
# budgets"): one CE and one tube RTI counted under valgrind's callgrind against the committed
# budgets. Counted in the portable Release build only: the sanitizers and -march=native change
# the counts (and valgrind cannot run a sanitized program). The self-test runs everywhere.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME InstructionBudget.CheckFailsWhenItMust
         COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/perf/instruction_budget.py
                 --self-test)
# The header folders include one way (scripts/check_layers.py, README.md "The map"), and the
# check catches an include that goes up.
add_test(NAME Layers.IncludesGoOneWay
         COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/check_layers.py
                 ${PROJECT_SOURCE_DIR})
add_test(NAME Layers.CheckCatchesAnUpwardInclude
         COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/check_layers.py --self-test)
# Every relative link of the Markdown pages resolves, to a file and a heading
# (scripts/check_doc_links.py), and the check catches a broken one.
add_test(NAME Docs.LinksResolve
         COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/check_doc_links.py
                 ${PROJECT_SOURCE_DIR})
add_test(NAME Docs.LinkCheckCatchesABrokenLink
         COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/check_doc_links.py
                 --self-test)
# scripts/perf_table.py, the performance page's table, on a short bench of every model.
add_test(NAME PerfTable.EveryModelHasAColumn
         COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/perf/perf_table_test.py
                 $<TARGET_FILE:tubempc_app>)
# The installed package: install into a temporary prefix, build and run examples/cpp against it
# (tests/package/consumer_test.sh; about 100 s, most of it compiling the example), and with the
# Python module examples/python/quadrotor.py against the installed module.
add_test(NAME Package.InstalledConsumerBuildsAndRuns
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package/consumer_test.sh ${PROJECT_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR} $<$<BOOL:${TUBEMPC_BUILD_PYTHON}>:${Python_EXECUTABLE}>)
# Both run benchmarks or a compile: the Release pass runs them, the sanitizer pass skips them.
set_tests_properties(PerfTable.EveryModelHasAColumn Package.InstalledConsumerBuildsAndRuns
                     PROPERTIES LABELS slow TIMEOUT 900)
if(CMAKE_BUILD_TYPE STREQUAL "Release" AND NOT TUBEMPC_NATIVE AND NOT TUBEMPC_SANITIZE)
  add_executable(tubempc_rti_instructions perf/rti_instructions.cpp)
  target_link_libraries(tubempc_rti_instructions PRIVATE tubempc_test_support tubempc_warnings)
  add_test(NAME InstructionBudget.CeAndTubeRtiWithinBudget
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/perf/instruction_budget.py
                   $<TARGET_FILE:tubempc_rti_instructions>
                   ${CMAKE_CURRENT_SOURCE_DIR}/perf/budgets.json)
  set_tests_properties(InstructionBudget.CeAndTubeRtiWithinBudget PROPERTIES TIMEOUT 900)
endif()

# The example of every API page (docs/api/<page>.md, one ```cpp block each) is extracted,
# compiled and run, so that the pages cannot drift from the headers. Not in the sanitizer
# build: the Release pass has compiled and run them.
if(NOT TUBEMPC_SANITIZE)
  file(GLOB api_pages CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/docs/api/*.md)
  list(FILTER api_pages EXCLUDE REGEX "README\\.md$")
  set(doc_dir ${CMAKE_CURRENT_BINARY_DIR}/doc_examples)
  foreach(page IN LISTS api_pages)
    get_filename_component(name ${page} NAME_WE)
    add_custom_command(
      OUTPUT ${doc_dir}/${name}.cpp
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/docs/extract_examples.py
              ${doc_dir} ${page}
      DEPENDS ${page} ${CMAKE_CURRENT_SOURCE_DIR}/docs/extract_examples.py
      COMMENT "Extracting the example of docs/api/${name}.md")
    add_executable(doc_example_${name} ${doc_dir}/${name}.cpp)
    target_link_libraries(doc_example_${name} PRIVATE tubempc_scenario)
    # From the source tree: the examples read models/<name>/scenario.toml by relative path.
    add_test(NAME DocExample.${name} COMMAND doc_example_${name}
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  endforeach()
endif()

# The Python module (python/, docs/python.md) against the program of the same build: same
# scenario and seeds, same results (tests/python). Not in the sanitizer build, which has no
# module.
if(TUBEMPC_BUILD_PYTHON)
  foreach(suite bindings campaign)
    add_test(NAME Python.${suite} COMMAND ${Python_EXECUTABLE} -m unittest -v test_${suite}
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python)
    set_tests_properties(
      Python.${suite}
      PROPERTIES ENVIRONMENT
                 "PYTHONPATH=${PROJECT_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1;TUBEMPC_EXE=$<TARGET_FILE:tubempc_app>;TUBEMPC_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
                 TIMEOUT 900)
  endforeach()
endif()
