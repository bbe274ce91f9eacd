// Preparation and feedback (docs/qp.md, "Preparation and feedback"): prepare() factorises H
// and the warm-start working set ahead of solve(). A prepared solve must give the result of
// the unprepared one bit for bit, and any change of what the preparation used must make
// solve() start afresh (again with the unprepared result).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "alloc_counter.hpp"
#include "qp/random_qp.hpp"
#include "tubempc/qp/qp_solver.hpp"

using namespace tubempc;
using namespace tubempc::qptest;

namespace {

// Bitwise equality of two solutions (values, sets, step counts).
void expectIdentical(const QpSolution& a, const QpSolution& b, const char* what) {
  EXPECT_EQ(a.info.status, b.info.status) << what;
  EXPECT_TRUE(a.x == b.x) << what;
  EXPECT_TRUE(a.yBound == b.yBound) << what;
  EXPECT_TRUE(a.yConstr == b.yConstr) << what;
  EXPECT_EQ(a.boundSet, b.boundSet) << what;
  EXPECT_EQ(a.constrSet, b.constrSet) << what;
  EXPECT_EQ(a.info.iterations, b.info.iterations) << what;
  EXPECT_EQ(a.info.warmStartCount, b.info.warmStartCount) << what;
  EXPECT_EQ(a.info.activeCount, b.info.activeCount) << what;
}

// The next "sample" of an MPC-like sequence: H scaled (so that it is refactorised), the
// gradient and the finite bounds perturbed.
void perturb(DenseQp& qp, int s, std::mt19937_64& rng) {
  std::normal_distribution<double> N(0.0, 1.0);
  qp.H *= 1.0 + 1e-4 * s;
  for (int i = 0; i < qp.nv(); ++i) qp.g(i) += 1e-2 * N(rng) * (1 + std::abs(qp.g(i)));
  for (int r = 0; r < qp.nc(); ++r) {
    const double d = 1e-3 * N(rng);
    if (qp.lbA(r) == qp.ubA(r)) {
      qp.lbA(r) += d;
      qp.ubA(r) = qp.lbA(r);
    } else {
      if (std::isfinite(qp.lbA(r))) qp.lbA(r) += d;
      if (std::isfinite(qp.ubA(r))) qp.ubA(r) += d;
    }
  }
}

struct Case {
  int nv, nc;
  double cond;
};

}  // namespace

TEST(DenseQpPrepare, PreparedSolvesMatchUnpreparedBitForBit) {
  int prepared = 0, warmRows = 0, steps = 0;
  for (const Case c : {Case{18, 40, 1e3}, Case{30, 60, 1e5}, Case{105, 200, 1e2}}) {
    for (std::uint64_t seed = 1; seed <= 4; ++seed) {
      RandomQpSpec sp;
      sp.nv = c.nv;
      sp.nc = c.nc;
      sp.cond = c.cond;
      sp.eqFraction = 0.05 * static_cast<double>(seed % 3);
      PlantedQp P = randomFeasibleQp(sp, 31 * seed + c.nv);
      DenseQpSolver a(c.nv, c.nc), b(c.nv, c.nc);
      QpSolution sa(c.nv, c.nc), sb(c.nv, c.nc);
      std::mt19937_64 rng(seed);
      for (int s = 0; s < 12; ++s) {
        ASSERT_EQ(a.prepare(P.qp), QpPrepareStatus::Ready);
        EXPECT_TRUE(a.isPrepared());
        const QpStatus st = a.solve(P.qp, sa);
        EXPECT_FALSE(a.isPrepared());
        b.solve(P.qp, sb);
        expectIdentical(sa, sb, "sequence");
        EXPECT_TRUE(sa.info.prepared);
        EXPECT_FALSE(sb.info.prepared);
        EXPECT_EQ(st, QpStatus::Optimal);
        prepared += sa.info.prepared;
        warmRows += sa.info.warmStartCount;
        steps += sa.info.iterations;
        perturb(P.qp, s, rng);
      }
    }
  }
  std::printf("[ info ] %d prepared solves, %d warm rows prepared, %d steps in solve\n", prepared,
              warmRows, steps);
  EXPECT_GT(warmRows, 0);
}

// Each change between prepare() and solve() that the preparation depends on: solve() must
// notice it and give what a solver without prepare() gives.
TEST(DenseQpPrepare, ChangesAfterPrepareAreNoticed) {
  const int nv = 30, nc = 60;
  RandomQpSpec sp;
  sp.nv = nv;
  sp.nc = nc;
  sp.eqFraction = 0.1;
  sp.activeFraction = 0.4;
  const PlantedQp P0 = randomFeasibleQp(sp, 5);
  enum Change { HEntry, WarmRowA, BoundToInf, NewEquality, OtherObject, WarmReset, Options };
  for (int change = HEntry; change <= Options; ++change) {
    DenseQp qp = P0.qp;
    DenseQpSolver a(nv, nc), b(nv, nc);
    QpSolution sa(nv, nc), sb(nv, nc);
    ASSERT_EQ(a.solve(qp, sa), QpStatus::Optimal);
    ASSERT_EQ(b.solve(qp, sb), QpStatus::Optimal);
    ASSERT_EQ(a.prepare(qp), QpPrepareStatus::Ready);
    // A general row and a bound of the warm set (the planted optimum has both).
    int row = -1, var = -1;
    for (int r = 0; r < nc && row < 0; ++r)
      if (sa.constrSet[r] == ActiveSide::Lower || sa.constrSet[r] == ActiveSide::Upper) row = r;
    for (int i = 0; i < nv && var < 0; ++i)
      if (sa.boundSet[i] == ActiveSide::Lower || sa.boundSet[i] == ActiveSide::Upper) var = i;
    ASSERT_GE(row, 0);
    ASSERT_GE(var, 0);
    DenseQp other = qp;
    const DenseQp* target = &qp;
    switch (change) {
      case HEntry:
        qp.H(0, 0) *= 1.5;
        break;
      case WarmRowA:
        qp.A(row, 0) += 0.25;
        break;
      case BoundToInf:
        if (sa.constrSet[row] == ActiveSide::Lower)
          qp.lbA(row) = -INFINITY;
        else
          qp.ubA(row) = INFINITY;
        break;
      case NewEquality:
        qp.lb(var) = qp.ub(var) = sa.x(var);
        break;
      case OtherObject:
        target = &other;
        break;
      case WarmReset:
        a.setWarmStart(sb);
        b.setWarmStart(sb);
        break;
      case Options: {
        QpOptions o = a.options();
        o.refinementSteps = 1;
        a.setOptions(o);
        b.setOptions(o);
        break;
      }
    }
    if (change == WarmReset || change == Options) EXPECT_FALSE(a.isPrepared());
    const QpStatus st = a.solve(*target, sa);
    b.solve(*target, sb);
    EXPECT_FALSE(sa.info.prepared) << change;
    EXPECT_EQ(st, sb.info.status) << change;
    expectIdentical(sa, sb, "changed after prepare");
  }
}

// The relaxed re-solve of the RTI: the first solve uses the preparation, the second starts
// afresh on the same factor, both as without prepare().
TEST(DenseQpPrepare, SecondSolveStartsAfresh) {
  const PlantedQp P = randomFeasibleQp(RandomQpSpec{18, 40}, 3);
  DenseQp qp = P.qp;
  DenseQpSolver a(18, 40), b(18, 40);
  QpSolution sa(18, 40), sb(18, 40);
  ASSERT_EQ(a.solve(qp, sa), QpStatus::Optimal);
  ASSERT_EQ(b.solve(qp, sb), QpStatus::Optimal);
  ASSERT_EQ(a.prepare(qp), QpPrepareStatus::Ready);
  qp.g *= 1.1;
  a.solve(qp, sa);
  b.solve(qp, sb);
  EXPECT_TRUE(sa.info.prepared);
  expectIdentical(sa, sb, "first");
  qp.lbA = qp.lbA.cwiseMin(0.0);
  qp.ubA = qp.ubA.cwiseMax(0.0);
  a.solve(qp, sa);
  b.solve(qp, sb);
  EXPECT_FALSE(sa.info.prepared);
  expectIdentical(sa, sb, "second");
}

TEST(DenseQpPrepare, InvalidInputIsReported) {
  const PlantedQp P = randomFeasibleQp(RandomQpSpec{10, 20}, 4);
  DenseQpSolver solver(10, 20);
  QpSolution sol(10, 20);
  DenseQp wrong(10, 21);
  EXPECT_EQ(solver.prepare(wrong), QpPrepareStatus::InvalidInput);
  EXPECT_FALSE(solver.isPrepared());
  for (int what = 0; what < 3; ++what) {
    DenseQp qp = P.qp;
    if (what == 0) qp.H(2, 5) = NAN;
    if (what == 1) qp.A(7, 3) = INFINITY;
    if (what == 2) qp.H(4, 4) = -1.0;  // not positive definite
    EXPECT_EQ(solver.prepare(qp), QpPrepareStatus::InvalidInput) << what;
    EXPECT_FALSE(solver.isPrepared());
    EXPECT_EQ(solver.solve(qp, sol), QpStatus::InvalidInput) << what;
  }
  DenseQp qp = P.qp;
  EXPECT_EQ(solver.prepare(qp), QpPrepareStatus::Ready);
  EXPECT_EQ(solver.solve(qp, sol), QpStatus::Optimal);
  // Resized after prepare(): caught before anything reads it.
  EXPECT_EQ(solver.prepare(qp), QpPrepareStatus::Ready);
  qp.H = MatXX::Identity(5, 5);
  EXPECT_EQ(solver.solve(qp, sol), QpStatus::InvalidInput);
  EXPECT_FALSE(solver.isPrepared());
  EXPECT_STREQ(to_string(QpPrepareStatus::Ready), "Ready");
  EXPECT_STREQ(to_string(QpPrepareStatus::InvalidInput), "InvalidInput");
}

TEST(DenseQpPrepare, PrepareAndSolveDoNotAllocate) {
  for (const Case c : {Case{18, 40, 1e3}, Case{105, 200, 1e2}}) {
    RandomQpSpec sp;
    sp.nv = c.nv;
    sp.nc = c.nc;
    sp.cond = c.cond;
    PlantedQp P = randomFeasibleQp(sp, 8);
    DenseQpSolver solver(c.nv, c.nc);
    QpSolution sol(c.nv, c.nc);
    std::mt19937_64 rng(2);
    ASSERT_EQ(solver.solve(P.qp, sol), QpStatus::Optimal);
    tubempc::testing::AllocationScope scope;
    for (int s = 0; s < 4; ++s) {
      perturb(P.qp, s, rng);
      EXPECT_EQ(solver.prepare(P.qp), QpPrepareStatus::Ready);
      EXPECT_EQ(solver.solve(P.qp, sol), QpStatus::Optimal);
    }
    EXPECT_EQ(scope.heapCalls(), 0u);
  }
}
