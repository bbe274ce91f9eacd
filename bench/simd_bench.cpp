// The multi-versioned axpy (core/simd.hpp) against the same loop compiled for the build's
// baseline (SSE2 in the portable build), on a tube-sized row (100: nz + nv of the quadrotor's
// tube) and a CE-sized one (13). Run: ./build/bench/tubempc_bench --benchmark_filter=Axpy
#include <benchmark/benchmark.h>

#include <vector>

#include "tubempc/core/simd.hpp"

namespace {

// The baseline: the same loop, kept out of line so that it is compiled once, as the build's
// other code is.
[[gnu::noinline]] void plainAxpy(int n, double a, const double* __restrict x,
                                 double* __restrict y) {
  for (int i = 0; i < n; ++i) y[i] += a * x[i];
}

template <bool Simd>
void BM_Axpy(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0));
  std::vector<double> x(static_cast<std::size_t>(n), 1.0), y(static_cast<std::size_t>(n), 0.0);
  for (auto _ : st) {
    if constexpr (Simd)
      tubempc::simd::axpy(n, 1e-9, x.data(), y.data());
    else
      plainAxpy(n, 1e-9, x.data(), y.data());
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  st.SetLabel(Simd ? tubempc::simd::isa() : "baseline");
}

}  // namespace

BENCHMARK(BM_Axpy<false>)->Name("BM_AxpyBaseline")->Arg(13)->Arg(100)->Arg(6500);
BENCHMARK(BM_Axpy<true>)->Name("BM_AxpySimd")->Arg(13)->Arg(100)->Arg(6500);
