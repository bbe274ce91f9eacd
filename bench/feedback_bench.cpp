// One evaluation of the boundary feedback law mu (the low-level loop's work per fine
// step) and the per-sample preparation. Run: ./build/bench/tubempc_bench --benchmark_filter=Mu
#include <benchmark/benchmark.h>

#include "quadrotor/quadrotor.hpp"
#include "tubempc/control/boundary_feedback.hpp"

using namespace tubempc;

namespace {
struct MuPoint {
  Quadrotor m;
  Vec<10> q = Vec<10>::Constant(0.1);
  Mat<10, 10> Q;
  Mat<3, 10> K;
  FeedbackSample<10, 3> fs;
  MuPoint() {
    Mat<10, 10> X = Mat<10, 10>::Random();
    Q = 1e-3 * (X * X.transpose() + Mat<10, 10>::Identity());
    K = 0.01 * Mat<3, 10>::Random();
    prepareFeedback<10, 3>(q, Q, m.hoverInput(), K, m.system().G, fs);
  }
};
}  // namespace

static void BM_MuEvaluate(benchmark::State& st) {
  MuPoint p;
  Vec<10> x = p.q + 0.01 * Vec<10>::Random();
  Vec<3> u;
  for (auto _ : st) {
    benchmark::DoNotOptimize(x);
    mu<10, 3>(p.fs, x, u);
    benchmark::DoNotOptimize(u);
  }
}
BENCHMARK(BM_MuEvaluate);

static void BM_MuPrepareSample(benchmark::State& st) {
  MuPoint p;
  for (auto _ : st) {
    prepareFeedback<10, 3>(p.q, p.Q, p.m.hoverInput(), p.K, p.m.system().G, p.fs);
    benchmark::DoNotOptimize(p.fs);
  }
}
BENCHMARK(BM_MuPrepareSample);
