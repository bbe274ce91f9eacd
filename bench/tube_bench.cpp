// Benchmarks of the tube layer: Phi (the tube ODE), the quadrotor bounder, and the
// heuristic tube (offline). Run: ./build/bench/tubempc_bench --benchmark_filter=Tube
#include <benchmark/benchmark.h>

#include "quadrotor/bounder.hpp"
#include "quadrotor/task.hpp"
#include "support/quadrotor_instances.hpp"  // the shared instances
#include "tubempc/tube/heuristic_tube.hpp"

using namespace tubempc;
using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;

namespace {
struct TubePoint {
  Quadrotor m;
  QuadrotorBounder b{m};
  Dyn dyn{m, b};
  Vec<10> q = (Vec<10>() << 1, 2, 3, 0.5, -0.2, 0.1, 0.15, -0.05, 0.3, -0.1).finished();
  Mat<10, 10> Q;
  Mat<3, 10> K;
  TubePoint() {
    Mat<10, 10> X = Mat<10, 10>::Random();
    Q = 1e-3 * (X * X.transpose() + Mat<10, 10>::Identity());
    K = Mat<3, 10>::Random();
  }
};
}  // namespace

static void BM_TubePhi(benchmark::State& st) {
  TubePoint p;
  Mat<10, 10> Qdot;
  for (auto _ : st) {
    p.dyn.phi<double>(p.q, p.Q, 0.7, 5.0, p.K, Qdot);
    benchmark::DoNotOptimize(Qdot);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_TubePhi);

static void BM_TubeRhsPacked(benchmark::State& st) {
  TubePoint p;
  const Vec<65> z = Dyn::Layout::packState(p.q, p.Q);
  const Vec<35> v = Dyn::Layout::packControls(0.7, 5.0, Vec<3>(0.1, 0, 10), p.K);
  Vec<65> zdot;
  for (auto _ : st) {
    p.dyn.rhs<double>(z, v, zdot);
    benchmark::DoNotOptimize(zdot);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_TubeRhsPacked);

static void BM_TubeBounder(benchmark::State& st) {
  TubePoint p;
  Mat<10, 10> Om;
  for (auto _ : st) {
    p.b.omega<double>(p.q, p.Q, Om);
    benchmark::DoNotOptimize(Om);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_TubeBounder);

static void BM_TubeHeuristicTube(benchmark::State& st) {
  TubePoint p;
  QuadrotorTask task;
  auto centre = [&](int, const Vec<10>&) { return p.m.hoverInput(); };
  for (auto _ : st) {
    auto ht = buildHeuristicTube(p.dyn, task.x0, 1e-4, 3, 0.2, 3, centre);
    benchmark::DoNotOptimize(ht.tube.z.back());
  }
}
BENCHMARK(BM_TubeHeuristicTube)->Unit(benchmark::kMillisecond);
