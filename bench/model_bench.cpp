// Benchmarks of the model layer: f and its automatic-differentiation Jacobians.
#include <benchmark/benchmark.h>

#include "quadrotor/quadrotor.hpp"
#include "tubempc/model/derivatives.hpp"

using namespace tubempc;

static void BM_QuadrotorF(benchmark::State& st) {
  Quadrotor m;
  Vec<10> x = Vec<10>::Constant(0.1), out;
  Vec<3> w = Vec<3>::Zero();
  for (auto _ : st) {
    m.f<double>(x, w, out);
    benchmark::DoNotOptimize(out);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_QuadrotorF);

static void BM_QuadrotorLinearize(benchmark::State& st) {
  Quadrotor m;
  Vec<10> x = Vec<10>::Constant(0.1);
  Vec<3> w = Vec<3>::Zero();
  Mat<10, 10> A;
  Mat<10, 3> B;
  for (auto _ : st) {
    linearize(m, x, w, A, B);
    benchmark::DoNotOptimize(A);
    benchmark::DoNotOptimize(B);
  }
}
BENCHMARK(BM_QuadrotorLinearize);
