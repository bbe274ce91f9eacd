find_package(benchmark REQUIRED)
# Every bench/*_bench.cpp goes into one Google Benchmark binary: tubempc_bench.
file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS *_bench.cpp)
add_executable(tubempc_bench ${BENCH_SOURCES})
target_link_libraries(tubempc_bench PRIVATE tubempc_test_support tubempc_warnings benchmark::benchmark benchmark::benchmark_main)
