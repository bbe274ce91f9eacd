# What the tests and the benchmarks share: the quadrotor's heavy template instances, compiled
# once (quadrotor_instances.hpp), and its controllers' settings from a scenario
# (quadrotor_config.hpp). Included as "support/<file>".
add_library(tubempc_test_support STATIC quadrotor_config.cpp quadrotor_instances_ce.cpp
                                        quadrotor_instances_controller.cpp
                                        quadrotor_instances_tube.cpp)
target_include_directories(tubempc_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(tubempc_test_support PUBLIC tubempc_scenario PRIVATE tubempc_warnings)
