# What the tests and the benchmarks share: the quadrotor's controllers' settings from a scenario
# (quadrotor_config.hpp) and the declarations of its heavy template instances, which the
# library defines (quadrotor_instances.hpp). Included as "support/<file>".
add_library(tubempc_test_support STATIC quadrotor_config.cpp)
target_include_directories(tubempc_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(tubempc_test_support PUBLIC tubempc_scenario PRIVATE tubempc_warnings)
