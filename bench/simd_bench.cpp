// The multi-versioned sparse row product (core/simd.hpp), the RK4 sensitivities' kernel, against
// the same loop compiled for the build's baseline (SSE2 in the portable build): a tube-sized row
// (13 entries over rows of 100: nz + nv of the quadrotor's tube) and a CE-sized one (2 entries
// over rows of 13). Run: ./build/bench/tubempc_bench --benchmark_filter=SparseRow
#include <benchmark/benchmark.h>

#include <vector>

#include "tubempc/core/simd.hpp"

namespace {

// The baseline: one axpy per entry, kept out of line so that it is compiled once, as the
// build's other code is (the same sums in the same order as the kernel's).
[[gnu::noinline]] void plainRowProduct(int n, int ne, const double* vals, const int* cols,
                                       const double* X, int ld, double* d) {
  for (int j = 0; j < n; ++j) d[j] = 0;
  for (int e = 0; e < ne; ++e)
    for (int j = 0; j < n; ++j) d[j] += vals[e] * X[static_cast<long>(cols[e]) * ld + j];
}

template <bool Simd>
void BM_SparseRow(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0)), ne = static_cast<int>(st.range(1)), rows = 65;
  std::vector<double> X(static_cast<std::size_t>(rows) * n, 1e-3), d(static_cast<std::size_t>(n));
  std::vector<double> vals(static_cast<std::size_t>(ne), 0.5);
  std::vector<int> cols(static_cast<std::size_t>(ne));
  for (int e = 0; e < ne; ++e) cols[e] = (e * 5) % rows;
  for (auto _ : st) {
    if constexpr (Simd)
      tubempc::simd::sparseRowProduct(n, ne, vals.data(), cols.data(), X.data(), n, d.data());
    else
      plainRowProduct(n, ne, vals.data(), cols.data(), X.data(), n, d.data());
    benchmark::DoNotOptimize(d.data());
    benchmark::ClobberMemory();
  }
  st.SetLabel(Simd ? tubempc::simd::isa() : "baseline");
}

}  // namespace

BENCHMARK(BM_SparseRow<false>)->Name("BM_SparseRowBaseline")->Args({100, 13})->Args({13, 2});
BENCHMARK(BM_SparseRow<true>)->Name("BM_SparseRowSimd")->Args({100, 13})->Args({13, 2});
