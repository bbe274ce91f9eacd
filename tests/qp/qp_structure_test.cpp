// Structure of H (docs/qp.md, "Structure of H"): a diagonal-plus-block Hessian is factorised
// on its coupled block only, a dense one densely, and an unchanged H is not refactorised.
// Every case is compared with the dense path (QpOptions::exploitStructure = false).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "alloc_counter.hpp"
#include "qp/random_qp.hpp"
#include "tubempc/qp/qp_solver.hpp"

using namespace tubempc;
using namespace tubempc::qptest;

namespace {

constexpr double kAgree = 1e-12;  // relative agreement with the dense path (round-off only)

// Relative distance of a and b, scaled by the larger norm (at least 1).
double relDiff(const VecX& a, const VecX& b) {
  return (a - b).lpNorm<Eigen::Infinity>() /
         std::max({1.0, a.lpNorm<Eigen::Infinity>(), b.lpNorm<Eigen::Infinity>()});
}

// Replaces the Hessian of a planted QP by H (upper triangle read), keeping its optimum: the
// gradient moves by -(H - H_old) x*, so the same x*, multipliers and active set are optimal.
void setHessian(PlantedQp& P, const MatXX& H) {
  const MatXX Hold = P.qp.H.selfadjointView<Eigen::Upper>();
  const MatXX Hnew = H.selfadjointView<Eigen::Upper>();
  P.qp.g -= (Hnew - Hold) * P.xStar;
  P.qp.H = H;
}

// The tube QP's pattern: `intervals` blocks of `per` controls whose first `coupled` entries
// couple across all blocks (a dense SPD block on those indices); the rest is diagonal with
// weights spread over four decades. Only the upper triangle is filled.
MatXX blockPlusDiagonal(int intervals, int per, int coupled, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int n = intervals * per, nb = intervals * coupled;
  std::vector<int> idx;
  for (int k = 0; k < intervals; ++k)
    for (int i = 0; i < coupled; ++i) idx.push_back(k * per + i);
  const MatXX B = randomSpd(nb, 1e4, rng);
  MatXX H = MatXX::Zero(n, n);
  for (int i = 0; i < n; ++i) H(i, i) = std::pow(10.0, -2.0 + 4.0 * U(rng));
  for (int jj = 0; jj < nb; ++jj)
    for (int ii = 0; ii <= jj; ++ii) H(idx[ii], idx[jj]) = B(ii, jj);
  return H;
}

struct Pair {
  QpStatus structured, dense;
  QpSolution s, d;
  Pair(int nv, int nc) : s(nv, nc), d(nv, nc) {}
};

double worstAgreement = 0;  // largest relative difference seen, printed by the first test

// Solves qp cold with and without the structure and checks the two agree.
void expectSameAsDense(const DenseQp& qp, const char* what) {
  const int nv = qp.nv(), nc = qp.nc();
  QpOptions denseOpt;
  denseOpt.exploitStructure = false;
  DenseQpSolver structured(nv, nc), dense(nv, nc, denseOpt);
  Pair p(nv, nc);
  p.structured = structured.solve(qp, p.s);
  p.dense = dense.solve(qp, p.d);
  ASSERT_EQ(p.structured, QpStatus::Optimal) << what;
  ASSERT_EQ(p.dense, QpStatus::Optimal) << what;
  worstAgreement = std::max({worstAgreement, relDiff(p.s.x, p.d.x), relDiff(p.s.yBound, p.d.yBound),
                             relDiff(p.s.yConstr, p.d.yConstr)});
  EXPECT_LT(relDiff(p.s.x, p.d.x), kAgree) << what;
  EXPECT_LT(relDiff(p.s.yBound, p.d.yBound), kAgree) << what;
  EXPECT_LT(relDiff(p.s.yConstr, p.d.yConstr), kAgree) << what;
  EXPECT_EQ(p.s.boundSet, p.d.boundSet) << what;
  EXPECT_EQ(p.s.constrSet, p.d.constrSet) << what;
  EXPECT_LT(kktResiduals(qp, p.s).worst(), 1e-9) << what;
}

RandomQpSpec tubeSpec(double activeFraction) {
  RandomQpSpec sp;
  sp.nv = 105;
  sp.nc = 200;
  sp.cond = 1e2;
  sp.eqFraction = 0.02;
  sp.activeFraction = activeFraction;
  sp.boundFraction = 0.9;
  return sp;
}

}  // namespace

// The tube-like pattern (105 = 3 x 35 controls, a 9 x 9 coupled block): same solution as
// the dense factorisation, cold and over a warm-started sequence.
TEST(DenseQpStructure, DiagonalPlusBlockAgreesWithDensePath) {
  std::mt19937_64 rng(71);
  for (int seed = 0; seed < 12; ++seed) {
    PlantedQp P = randomFeasibleQp(tubeSpec(0.05 + 0.05 * (seed % 4)), 500 + seed);
    setHessian(P, blockPlusDiagonal(3, 35, 3, rng));
    expectSameAsDense(P.qp, "diagonal plus block");
  }
  // Warm starts across nearby problems (the RTI's use) also match.
  PlantedQp P = randomFeasibleQp(tubeSpec(0.15), 77);
  setHessian(P, blockPlusDiagonal(3, 35, 3, rng));
  QpOptions denseOpt;
  denseOpt.exploitStructure = false;
  DenseQpSolver structured(105, 200), dense(105, 200, denseOpt);
  QpSolution s(105, 200), d(105, 200);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int k = 0; k < 8; ++k) {
    for (int i = 0; i < 105; ++i) P.qp.g(i) += 1e-3 * N(rng) * (1 + std::abs(P.qp.g(i)));
    ASSERT_EQ(structured.solve(P.qp, s), QpStatus::Optimal);
    ASSERT_EQ(dense.solve(P.qp, d), QpStatus::Optimal);
    worstAgreement = std::max({worstAgreement, relDiff(s.x, d.x), relDiff(s.yConstr, d.yConstr)});
    EXPECT_LT(relDiff(s.x, d.x), kAgree) << "sample " << k;
    EXPECT_LT(relDiff(s.yConstr, d.yConstr), kAgree) << "sample " << k;
    EXPECT_EQ(s.constrSet, d.constrSet) << "sample " << k;
  }
  std::printf("[ info ] structured vs dense path: worst relative difference of x, y %.1e\n",
              worstAgreement);
}

// Diagonal H (no coupled index at all) and a block that is all of H but one index.
TEST(DenseQpStructure, ExtremePatternsAgreeWithDensePath) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  PlantedQp P = randomFeasibleQp(tubeSpec(0.2), 901);
  MatXX H = MatXX::Zero(105, 105);
  for (int i = 0; i < 105; ++i) H(i, i) = 0.1 + U(rng);
  setHessian(P, H);
  expectSameAsDense(P.qp, "diagonal");
  MatXX D = randomSpd(105, 1e3, rng);
  D.row(40).setZero();
  D.col(40).setZero();
  D(40, 40) = 2.0;
  setHessian(P, D);
  expectSameAsDense(P.qp, "all but one coupled");
}

// Detection matters: a dense H with a diagonal that alone would be a valid (wrong) Hessian,
// and a coupling held only in the upper triangle (the lower one is zero), must be seen.
TEST(DenseQpStructure, CouplingIsDetected) {
  for (int seed = 0; seed < 6; ++seed) {
    PlantedQp P = randomFeasibleQp(tubeSpec(0.1), 1300 + seed);
    P.qp.H.triangularView<Eigen::StrictlyLower>().setZero();  // the solver reads the upper part
    QpSolution sol(105, 200);
    DenseQpSolver solver(105, 200);
    ASSERT_EQ(solver.solve(P.qp, sol), QpStatus::Optimal);
    EXPECT_LT(kktResiduals(P.qp, sol).worst(), 1e-9);
    EXPECT_LT((sol.x - P.xStar).norm(), 1e-7 * (1 + P.xStar.norm()));
    expectSameAsDense(P.qp, "dense, upper triangle only");
  }
  // A single coupling entry between two far-apart indices of an otherwise diagonal H.
  std::mt19937_64 rng(3);
  PlantedQp P = randomFeasibleQp(tubeSpec(0.1), 1400);
  MatXX H = MatXX::Zero(105, 105);
  for (int i = 0; i < 105; ++i) H(i, i) = 1.0 + i % 7;
  H(3, 90) = 0.9 * std::sqrt(H(3, 3) * H(90, 90));
  setHessian(P, H);
  QpSolution sol(105, 200);
  DenseQpSolver solver(105, 200);
  ASSERT_EQ(solver.solve(P.qp, sol), QpStatus::Optimal);
  EXPECT_LT((sol.x - P.xStar).norm(), 1e-7 * (1 + P.xStar.norm()));
  expectSameAsDense(P.qp, "one coupling entry");
}

// An unchanged H reuses the factorisation (the RTI's relaxed re-solve); a changed entry,
// even a single one of the upper triangle, and changed options refactorise. Every solve
// must equal a fresh solver's.
TEST(DenseQpStructure, UnchangedHessianIsReused) {
  std::mt19937_64 rng(9);
  PlantedQp P = randomFeasibleQp(tubeSpec(0.15), 2024);
  setHessian(P, blockPlusDiagonal(3, 35, 3, rng));
  DenseQpSolver solver(105, 200);
  QpSolution sol(105, 200), ref(105, 200);
  auto expectFresh = [&](const char* what) {
    solver.clearWarmStart();
    ASSERT_EQ(solver.solve(P.qp, sol), QpStatus::Optimal) << what;
    DenseQpSolver fresh(105, 200, solver.options());
    ASSERT_EQ(fresh.solve(P.qp, ref), QpStatus::Optimal) << what;
    EXPECT_EQ(sol.x, ref.x) << what;  // same factors, same operations: bit for bit
    EXPECT_EQ(sol.yConstr, ref.yConstr) << what;
  };
  expectFresh("first");
  P.qp.g(4) += 0.5;
  P.qp.lbA(7) -= 0.1;
  expectFresh("same H, other g and bounds");
  P.qp.H(3, 35) = 1e-4;  // a new coupling: the structure changes too
  P.qp.H(3, 3) += 1.0;
  expectFresh("one more coupling");
  P.qp.H(50, 50) *= 1.5;
  expectFresh("one diagonal entry");
  QpOptions o = solver.options();
  o.exploitStructure = false;
  solver.setOptions(o);
  expectFresh("dense path on the same H");
  // A not positive definite H is rejected even right after a successful solve.
  P.qp.H(50, 50) = -1.0;
  EXPECT_EQ(solver.solve(P.qp, sol), QpStatus::InvalidInput);
  P.qp.H(50, 50) = 1.0;
  o.exploitStructure = true;
  solver.setOptions(o);
  expectFresh("after a rejected H");
}

// The structured path and the reuse allocate nothing either.
TEST(DenseQpStructure, StructuredSolveDoesNotAllocate) {
  std::mt19937_64 rng(11);
  PlantedQp P = randomFeasibleQp(tubeSpec(0.15), 31);
  setHessian(P, blockPlusDiagonal(3, 35, 3, rng));
  DenseQpSolver solver(105, 200);
  QpSolution sol(105, 200);
  QpStatus first{}, again{}, changed{};
  tubempc::testing::AllocationScope scope;
  first = solver.solve(P.qp, sol);
  again = solver.solve(P.qp, sol);  // reuse
  P.qp.H(0, 0) += 1.0;
  changed = solver.solve(P.qp, sol);
  const std::size_t allocs = scope.allocations();
  EXPECT_EQ(first, QpStatus::Optimal);
  EXPECT_EQ(again, QpStatus::Optimal);
  EXPECT_EQ(changed, QpStatus::Optimal);
  EXPECT_EQ(allocs, 0u);
}
