// Benchmarks of the dense QP solver on condensed-MPC-like problems: cold vs warm-started
// solves at the certainty-equivalent size (18 x 40) and the tube size (105 x 200), the
// latter also with the tube QP's diagonal-plus-block Hessian.
//
// The QPs look like condensed MPC: H = Gamma^T Q Gamma + R from a random marginally stable
// linear system (dense, ill-conditioned), input boxes on every variable, general rows that
// are state constraints C x_k = C Gamma_k u + const, and an optimum planted with `active`
// constraints active (5-20). Warm runs cycle through a sequence of nearby problems (the next
// sample of an MPC loop: gradient perturbed by 1e-3, H scaled by 1 + 1e-4 s) and start from the
// previous active set.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "tubempc/qp/qp_solver.hpp"

using namespace tubempc;

namespace {

struct MpcLikeQp {
  DenseQp qp;
  int active;
  MpcLikeQp(int nv, int nc) : qp(nv, nc), active(0) {}
};

// coupled > 0 keeps the tube QP's Hessian pattern (docs/qp.md, "Structure of H"): only the
// first `coupled` inputs of every stage couple (the tube's centre inputs, through the
// least-squares cost), the others keep their diagonal entry alone.
MpcLikeQp makeMpcLikeQp(int nu, int horizon, int nc, int active, std::uint64_t seed,
                        int coupled = 0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int nx = std::max(4, nu + 2), nv = nu * horizon;
  MpcLikeQp out(nv, nc);
  DenseQp& qp = out.qp;
  // x_{k+1} = Ad x_k + Bd u_k with spectral radius about 1 (a plant plus integrators).
  MatXX Ad(nx, nx), Bd(nx, nu);
  for (int j = 0; j < nx; ++j)
    for (int i = 0; i < nx; ++i) Ad(i, j) = (i == j ? 1.0 : 0.0) + 0.3 * N(rng) / std::sqrt(nx);
  for (int j = 0; j < nu; ++j)
    for (int i = 0; i < nx; ++i) Bd(i, j) = 0.1 * N(rng);
  // Gamma: rows of block k map u_0..u_{k-1} to x_k.
  MatXX Gamma = MatXX::Zero(nx * horizon, nv);
  for (int k = 1; k <= horizon; ++k) {
    MatXX P = Bd;
    for (int j = k - 1; j >= 0; --j) {
      Gamma.block((k - 1) * nx, j * nu, nx, nu) = P;
      P = Ad * P;
    }
  }
  qp.H = Gamma.transpose() * Gamma + 1e-2 * MatXX::Identity(nv, nv);
  if (coupled > 0)  // a principal block plus a diagonal of a positive definite H: still so
    for (int j = 0; j < nv; ++j)
      for (int i = 0; i < nv; ++i)
        if (i != j && (i % nu >= coupled || j % nu >= coupled)) qp.H(i, j) = 0.0;
  // General rows: random state constraints c^T x_k at random stages.
  for (int r = 0; r < nc; ++r) {
    const int k = 1 + static_cast<int>(U(rng) * horizon) % horizon;
    VecX c(nx);
    for (int i = 0; i < nx; ++i) c(i) = N(rng);
    qp.A.row(r) = c.transpose() * Gamma.block((k - 1) * nx, 0, nx, nv);
  }
  // Plant the optimum: `active` constraints tight with positive multipliers (a mix of input
  // bounds and state rows), the rest inactive with a margin.
  VecX x(nv), yb = VecX::Zero(nv), yc = VecX::Zero(nc);
  for (int i = 0; i < nv; ++i) x(i) = 0.5 * N(rng);
  const VecX ax = qp.A * x;
  std::vector<int> ids(nv + nc);
  for (int i = 0; i < nv + nc; ++i) ids[i] = i;
  std::shuffle(ids.begin(), ids.end(), rng);
  for (int t = 0; t < nv + nc; ++t) {
    const int id = ids[t];
    const double v = id < nv ? x(id) : ax(id - nv);
    const double w = id < nv ? 1.0 : qp.A.row(id - nv).norm();
    double lo = v - w * (0.2 + U(rng)), hi = v + w * (0.2 + U(rng)), y = 0;
    if (t < active) {
      const double mult = 0.1 + U(rng);
      if (U(rng) < 0.5)
        lo = v, y = -mult;
      else
        hi = v, y = mult;
    }
    if (id < nv)
      qp.lb(id) = lo, qp.ub(id) = hi, yb(id) = y;
    else
      qp.lbA(id - nv) = lo, qp.ubA(id - nv) = hi, yc(id - nv) = y;
  }
  qp.g = -(qp.H * x + yb + qp.A.transpose() * yc);
  out.active = active;
  return out;
}

// A sequence of nearby problems, as consecutive MPC samples would give.
std::vector<DenseQp> sequence(int nu, int horizon, int nc, int active, int count, int coupled = 0) {
  const MpcLikeQp base = makeMpcLikeQp(nu, horizon, nc, active, 1234 + nc, coupled);
  std::vector<DenseQp> seq(count, base.qp);
  std::mt19937_64 rng(99);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int s = 1; s < count; ++s) {
    for (int i = 0; i < base.qp.nv(); ++i)
      seq[s].g(i) = seq[s - 1].g(i) + 1e-3 * N(rng) * (1 + std::abs(base.qp.g(i)));
    seq[s].H *= 1.0 + 1e-4 * s;  // a new linearisation: every sample factorises, as in the RTI
  }
  return seq;
}

void runQp(benchmark::State& st, bool warm, int coupled = 0, bool structure = true) {
  const int nu = static_cast<int>(st.range(0)), horizon = static_cast<int>(st.range(1));
  const int nc = static_cast<int>(st.range(2)), active = static_cast<int>(st.range(3));
  const std::vector<DenseQp> seq = sequence(nu, horizon, nc, active, 16, coupled);
  const int nv = nu * horizon;
  QpOptions opt;
  opt.exploitStructure = structure;
  DenseQpSolver solver(nv, nc, opt);
  QpSolution sol(nv, nc);
  solver.solve(seq.back(), sol);  // warm runs start from a previous sample's active set
  std::size_t k = 0;
  double iters = 0, act = 0, failures = 0;
  for (auto _ : st) {
    if (!warm) solver.clearWarmStart();
    const QpStatus s = solver.solve(seq[k], sol);
    benchmark::DoNotOptimize(sol.x.data());
    benchmark::ClobberMemory();
    failures += s != QpStatus::Optimal;
    iters += sol.info.iterations;
    act += sol.info.activeCount;
    k = (k + 1) % seq.size();
  }
  st.counters["iters"] = benchmark::Counter(iters, benchmark::Counter::kAvgIterations);
  st.counters["active"] = benchmark::Counter(act, benchmark::Counter::kAvgIterations);
  st.counters["failed"] = failures;
}

void BM_QpCold(benchmark::State& st) { runQp(st, false); }
void BM_QpWarm(benchmark::State& st) { runQp(st, true); }

// Arguments: nu, horizon, nc, active constraints at the optimum.
void mpcSizes(benchmark::internal::Benchmark* b) {
  b->ArgNames({"nu", "N", "nc", "act"});
  b->Args({3, 6, 40, 5});  // certainty-equivalent MPC: 18 variables
  b->Args({3, 6, 40, 10});
  b->Args({35, 3, 200, 5});  // condensed tube MPC: 105 variables
  b->Args({35, 3, 200, 20});
  b->Unit(benchmark::kMicrosecond);
}

BENCHMARK(BM_QpCold)->Apply(mpcSizes);
BENCHMARK(BM_QpWarm)->Apply(mpcSizes);

// The tube QP's pattern: 3 x 35 controls, 3 coupled per stage (a 9 x 9 block plus a
// diagonal). Range 4: 1 = structure exploited (default), 0 = the dense path.
void tubeLike(benchmark::internal::Benchmark* b) {
  b->ArgNames({"nu", "N", "nc", "act", "structure"});
  for (const int structure : {1, 0}) {
    b->Args({35, 3, 200, 5, structure});
    b->Args({35, 3, 200, 20, structure});
  }
  b->Unit(benchmark::kMicrosecond);
}
void BM_QpTubeLikeCold(benchmark::State& st) { runQp(st, false, 3, st.range(4) != 0); }
void BM_QpTubeLikeWarm(benchmark::State& st) { runQp(st, true, 3, st.range(4) != 0); }
BENCHMARK(BM_QpTubeLikeCold)->Apply(tubeLike);
BENCHMARK(BM_QpTubeLikeWarm)->Apply(tubeLike);

// The floor of every solve: input check, Cholesky, U^-1 and one unconstrained minimiser.
// Two Hessians a rounding step apart alternate, so that every solve factorises; range 1 = 1
// solves one H throughout, which reuses the factorisation (the RTI's relaxed re-solve).
void BM_QpFactorOnly(benchmark::State& st) {
  const int nv = static_cast<int>(st.range(0));
  MpcLikeQp m = makeMpcLikeQp(nv / 3, 3, 0, 0, 5);
  m.qp.lb.setConstant(-INFINITY);
  m.qp.ub.setConstant(INFINITY);
  DenseQp other = m.qp;
  if (st.range(1) == 0) other.H(0, 0) = std::nextafter(other.H(0, 0), INFINITY);
  DenseQpSolver solver(nv, 0);
  QpSolution sol(nv, 0);
  bool flip = false;
  for (auto _ : st) {
    solver.solve(flip ? other : m.qp, sol);
    flip = !flip;
    benchmark::DoNotOptimize(sol.x.data());
  }
}
BENCHMARK(BM_QpFactorOnly)
    ->ArgNames({"nv", "sameH"})
    ->Args({18, 0})
    ->Args({105, 0})
    ->Args({18, 1})
    ->Args({105, 1})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
