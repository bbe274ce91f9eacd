cmake_minimum_required(VERSION 3.25)
project(tubempc VERSION 0.1.0 LANGUAGES CXX)

# Real-time robust nonlinear MPC with ellipsoidal tubes. See README.md and docs/.
option(TUBEMPC_NATIVE "Compile with -march=native (fastest, not portable)" OFF)
option(TUBEMPC_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(TUBEMPC_BUILD_TESTS "Build the GoogleTest suite" ON)
option(TUBEMPC_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(TUBEMPC_WITH_IPOPT "Build the Ipopt validation bridge" ON)
option(TUBEMPC_WITH_DSDP "Solve the invariant-set LMI with DSDP (libdsdp-dev)" ON)
# The Python module (docs/python.md). Not with the sanitizers: python3 itself would need
# their runtime preloaded.
option(TUBEMPC_BUILD_PYTHON "Build the Python module (pybind11-dev, python3-dev, python3-numpy)" ON)
if(TUBEMPC_SANITIZE)
  set(TUBEMPC_BUILD_PYTHON OFF)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
# For the sanitizer build: cheap to compile, still fast enough to run the Monte Carlo tests.
# No debug info (-g1 cost 18 % of the compile; reports still name the functions): add
# -DCMAKE_CXX_FLAGS=-g1 for file:line in a report.
set(CMAKE_CXX_FLAGS_SANITIZE "-O1")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

include(GNUInstallDirs)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
if(TUBEMPC_WITH_IPOPT)
  pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
endif()
if(TUBEMPC_BUILD_PYTHON)
  # Debian's interpreter, where python3-numpy and python3-dask are (a python3 earlier on PATH,
  # e.g. pyenv's, lacks them); -DPython_EXECUTABLE=... picks another.
  if(NOT Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.6 CONFIG REQUIRED)
  # The static libraries go into the module, a shared object.
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()
if(TUBEMPC_WITH_DSDP)
  find_path(DSDP_INCLUDE_DIR dsdp/dsdp5.h REQUIRED)
  find_library(DSDP_LIBRARY dsdp REQUIRED)
endif()

# Warnings: for this project's own code only (not a usage requirement of the package).
add_library(tubempc_warnings INTERFACE)
target_compile_options(tubempc_warnings INTERFACE -Wall -Wextra -Wpedantic)
# Code-generation flags every translation unit that includes the headers must share (Eigen's
# alignment follows -march, the sanitizers need their runtime): usage requirements of the core.
set(TUBEMPC_ABI_OPTIONS "")
set(TUBEMPC_ABI_LINK_OPTIONS "")
if(TUBEMPC_NATIVE)
  list(APPEND TUBEMPC_ABI_OPTIONS -march=native)
endif()
if(TUBEMPC_SANITIZE)
  # AddressSanitizer and the UndefinedBehaviorSanitizer checks that find arithmetic and
  # control-flow UB. Left out (docs/performance.md, "Build time"): alignment, null,
  # object-size, pointer-overflow, vptr, function and the nonnull attributes, which doubled the
  # compile of the template-heavy code; ASan reports null and out-of-object accesses itself,
  # and Eigen's own alignment assertions are on (the Sanitize build does not define NDEBUG).
  set(TUBEMPC_SANITIZERS address,signed-integer-overflow,shift,integer-divide-by-zero,bool,enum,return,unreachable,vla-bound,float-cast-overflow,bounds)
  list(APPEND TUBEMPC_ABI_OPTIONS -fsanitize=${TUBEMPC_SANITIZERS} -fno-omit-frame-pointer
       -fno-sanitize-recover=all)
  list(APPEND TUBEMPC_ABI_LINK_OPTIONS -fsanitize=${TUBEMPC_SANITIZERS})
endif()

# The libraries (docs/install.md): each with the usage requirements its users need.
#   tubempc::tubempc  the core: models' interface, tubes, OCPs, QP, RTI, controllers (Eigen)
#   tubempc::validate the Ipopt bridge (Ipopt private and optional: a stub reports its absence)
#   tubempc::scenario scenarios (TOML), the registered models, closed-loop runs (JSON results)
# and, not installed, tubempc_commands (the program's commands, CLI11) and the program.
file(GLOB TUBEMPC_CORE_SOURCES CONFIGURE_DEPENDS src/core/*.cpp src/qp/*.cpp src/tube/*.cpp)
add_library(tubempc_core STATIC ${TUBEMPC_CORE_SOURCES})
# The multi-versioned kernels must round alike in every clone (include/tubempc/core/simd.hpp).
set_source_files_properties(src/core/simd.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
set_source_files_properties(src/tube/shape_kernel.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
add_library(tubempc::tubempc ALIAS tubempc_core)
set_target_properties(tubempc_core PROPERTIES EXPORT_NAME tubempc OUTPUT_NAME tubempc)
target_include_directories(tubempc_core PUBLIC
                           $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(tubempc_core PUBLIC cxx_std_20)
target_compile_options(tubempc_core PUBLIC ${TUBEMPC_ABI_OPTIONS})
target_link_options(tubempc_core PUBLIC ${TUBEMPC_ABI_LINK_OPTIONS})
target_link_libraries(tubempc_core PUBLIC Eigen3::Eigen Threads::Threads
                                   PRIVATE $<BUILD_INTERFACE:tubempc_warnings>)
if(TUBEMPC_WITH_DSDP)
  # Only src/tube/invariant_lmi.cpp sees DSDP; the rest asks haveSdpSolver().
  # (<dsdp/dsdp5.h> is found under the standard include path; find_path above checks it.)
  set_source_files_properties(src/tube/invariant_lmi.cpp PROPERTIES
                              COMPILE_DEFINITIONS TUBEMPC_HAVE_DSDP=1)
  target_link_libraries(tubempc_core PRIVATE ${DSDP_LIBRARY})
endif()

add_library(tubempc_validate STATIC src/validate/ipopt_ocp.cpp)
add_library(tubempc::validate ALIAS tubempc_validate)
set_target_properties(tubempc_validate PROPERTIES EXPORT_NAME validate)
target_link_libraries(tubempc_validate PUBLIC tubempc_core
                                       PRIVATE $<BUILD_INTERFACE:tubempc_warnings>)
if(TUBEMPC_WITH_IPOPT)
  target_link_libraries(tubempc_validate PRIVATE PkgConfig::IPOPT)
  target_compile_definitions(tubempc_validate PUBLIC TUBEMPC_HAVE_IPOPT=1)
endif()

# The models: one folder each under models/, registered by its register.cpp (docs/models.md,
# "Adding a model"); the list of entries is generated from the folders.
set(TUBEMPC_GENERATED ${CMAKE_CURRENT_BINARY_DIR}/generated)
file(GLOB TUBEMPC_MODEL_REGISTERS CONFIGURE_DEPENDS models/*/register.cpp)
file(GLOB TUBEMPC_MODEL_SOURCES CONFIGURE_DEPENDS models/*/*.cpp)
# Each entry is checked against its folder when the list is first used (folderEntry,
# include/tubempc/scenario/model_folder.hpp): a model's name is its folder's.
set(TUBEMPC_MODEL_DECLS
    "const ModelEntry* folderEntry(std::string_view folder, const ModelEntry& entry);\n")
set(TUBEMPC_MODEL_REFS "")
# A model's stored invariant set (models/<name>/invariant_set.json, docs/invariant.md) is
# built in: shippedInvariantSet(name).
set(TUBEMPC_MODEL_SETS "")
file(GLOB TUBEMPC_MODEL_SET_FILES CONFIGURE_DEPENDS models/*/invariant_set.json)
foreach(reg IN LISTS TUBEMPC_MODEL_REGISTERS)
  get_filename_component(dir ${reg} DIRECTORY)
  get_filename_component(name ${dir} NAME)
  # The folder names the entry function modelEntry_<folder>() (docs/tutorial.md, step 2).
  if(NOT name MATCHES "^[A-Za-z_][A-Za-z0-9_]*$")
    message(FATAL_ERROR "models/${name}/register.cpp: a model folder's name must be a C++ "
                        "identifier (letters, digits, _): it names the entry modelEntry_${name}()")
  endif()
  string(APPEND TUBEMPC_MODEL_DECLS "const ModelEntry& modelEntry_${name}();\n")
  string(APPEND TUBEMPC_MODEL_REFS "folderEntry(\"${name}\", modelEntry_${name}()), ")
  if(${dir}/invariant_set.json IN_LIST TUBEMPC_MODEL_SET_FILES)
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${dir}/invariant_set.json)
    file(READ ${dir}/invariant_set.json set_json)
    string(APPEND TUBEMPC_MODEL_SETS
           "  if (model == \"${name}\") return R\"tubempc_embed(${set_json})tubempc_embed\";\n")
  endif()
endforeach()
configure_file(cmake/model_list.cpp.in ${TUBEMPC_GENERATED}/model_list.cpp @ONLY)
# scripts/figures.py and examples/quadrotor.toml are embedded, so that `tubempc run` works
# from any directory and without a source tree.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${CMAKE_CURRENT_SOURCE_DIR}/scripts/figures.py
             ${CMAKE_CURRENT_SOURCE_DIR}/examples/quadrotor.toml)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/scripts/figures.py TUBEMPC_FIGURES_PY)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/examples/quadrotor.toml TUBEMPC_DEFAULT_TOML)
configure_file(cmake/embedded.hpp.in ${TUBEMPC_GENERATED}/tubempc/embedded.hpp @ONLY)

file(GLOB TUBEMPC_SCENARIO_SOURCES CONFIGURE_DEPENDS src/scenario/*.cpp src/sim/*.cpp src/compose/*.cpp)
add_library(tubempc_scenario STATIC ${TUBEMPC_SCENARIO_SOURCES} ${TUBEMPC_MODEL_SOURCES}
                                    ${TUBEMPC_GENERATED}/model_list.cpp)
add_library(tubempc::scenario ALIAS tubempc_scenario)
set_target_properties(tubempc_scenario PROPERTIES EXPORT_NAME scenario)
# Models are included as "<name>/<name>.hpp".
target_include_directories(tubempc_scenario PUBLIC
                           $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/models>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/tubempc/models>
                           PRIVATE ${TUBEMPC_GENERATED})
target_link_libraries(tubempc_scenario PUBLIC tubempc_core tubempc_validate
                                              nlohmann_json::nlohmann_json
                                              tomlplusplus::tomlplusplus
                                       PRIVATE $<BUILD_INTERFACE:tubempc_warnings>)

file(GLOB TUBEMPC_COMMAND_SOURCES CONFIGURE_DEPENDS src/app/*.cpp)
add_library(tubempc_commands STATIC ${TUBEMPC_COMMAND_SOURCES})
target_include_directories(tubempc_commands PRIVATE ${TUBEMPC_GENERATED})
target_link_libraries(tubempc_commands PUBLIC tubempc_scenario CLI11::CLI11
                                       PRIVATE tubempc_warnings)

add_executable(tubempc_app apps/tubempc.cpp)
set_target_properties(tubempc_app PROPERTIES OUTPUT_NAME tubempc)
target_link_libraries(tubempc_app PRIVATE tubempc_commands tubempc_warnings)
# `--target tubempc` builds the program too. Ninja already knows the program's file `tubempc`
# as a target, and a second rule for that name would be an error there; Make does not.
if(NOT CMAKE_GENERATOR STREQUAL "Ninja")
  add_custom_target(tubempc)
  add_dependencies(tubempc tubempc_app)
endif()

include(cmake/install.cmake)
if(TUBEMPC_BUILD_PYTHON)
  add_subdirectory(python)
endif()

if(TUBEMPC_BUILD_TESTS OR TUBEMPC_BUILD_BENCH)
  add_subdirectory(tests/support)
endif()
if(TUBEMPC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TUBEMPC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
