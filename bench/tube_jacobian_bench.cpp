// The tube ODE Jacobian J = dF/d(z, v) (65 x 100) for the quadrotor: the structured
// TubeJacobian (tube/tube_jacobian.hpp) against one Dual<double, 100> over the whole
// right-hand side (the reference). Run:
//   ./build/bench/tubempc_bench --benchmark_filter=TubeJacobian --benchmark_repetitions=10
#include <benchmark/benchmark.h>

#include "quadrotor/bounder.hpp"
#include "support/quadrotor_instances.hpp"  // the shared instances
#include "tubempc/tube/tube_jacobian.hpp"

using namespace tubempc;

namespace {
using JacDyn = TubeDynamics<Quadrotor, QuadrotorBounder>;
constexpr int kNz = JacDyn::nz, kNv = JacDyn::nv;

struct JacPoint {
  Quadrotor m;
  QuadrotorBounder b{m};
  JacDyn dyn{m, b};
  Vec<kNz> z;
  Vec<kNv> v;
  JacPoint() {
    const Vec<10> q = (Vec<10>() << 1, 2, 3, 0.5, -0.2, 0.1, 0.15, -0.05, 0.3, -0.1).finished();
    const Mat<10, 10> X = Mat<10, 10>::Random();
    const Mat<10, 10> Q = 1e-3 * (X * X.transpose() + Mat<10, 10>::Identity());
    const Mat<3, 10> K = Mat<3, 10>::Random();
    z = JacDyn::Layout::packState(q, Q);
    v = JacDyn::Layout::packControls(0.7, 5.0, Vec<3>(0.1, 0, 10), K);
  }
};
}  // namespace

static void BM_TubeJacobianStructured(benchmark::State& st) {
  JacPoint p;
  TubeJacobian<JacDyn> jac(p.dyn);
  Vec<kNz> zdot;
  Eigen::MatrixXd J(kNz, kNz + kNv);
  for (auto _ : st) {
    benchmark::DoNotOptimize(jac.eval(p.z, p.v, zdot, J));
    benchmark::DoNotOptimize(J.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_TubeJacobianStructured)->Unit(benchmark::kMicrosecond);

static void BM_TubeJacobianDual(benchmark::State& st) {
  JacPoint p;
  using D = Dual<double, kNz + kNv>;
  Vec<kNz> zdot;
  Eigen::MatrixXd J(kNz, kNz + kNv);
  for (auto _ : st) {
    Vec<kNz, D> zz, out;
    Vec<kNv, D> vv;
    for (int i = 0; i < kNz; ++i) zz(i) = D::variable(p.z(i), i);
    for (int i = 0; i < kNv; ++i) vv(i) = D::variable(p.v(i), kNz + i);
    benchmark::DoNotOptimize(p.dyn.rhs<D>(zz, vv, out));
    for (int i = 0; i < kNz; ++i) {
      zdot(i) = out(i).v;
      for (int j = 0; j < kNz + kNv; ++j) J(i, j) = out(i).d[j];
    }
    benchmark::DoNotOptimize(J.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_TubeJacobianDual)->Unit(benchmark::kMicrosecond);
