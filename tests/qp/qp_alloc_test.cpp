// Real-time discipline: DenseQpSolver::solve() allocates nothing, in any outcome.
//
// AllocationScope (tests/alloc_counter.hpp) counts operator new and, through the linker's
// --wrap, malloc & co., also under AddressSanitizer.
#include <gtest/gtest.h>

#include <cmath>

#include "alloc_counter.hpp"
#include "qp/random_qp.hpp"
#include "tubempc/qp/qp_solver.hpp"

using namespace tubempc;
using namespace tubempc::qptest;

// The counter also sees the Eigen buffers allocated inside the static library (the solver's
// workspace is sized in src/qp/qp_solver.cpp), not only those of the test's own objects.
TEST(DenseQpAlloc, CounterSeesTheLibrarysEigenBuffers) {
  tubempc::testing::AllocationScope scope;
  {
    DenseQpSolver solver(18, 40);
    EXPECT_EQ(solver.info().iterations, 0);
  }
  EXPECT_GE(scope.allocations(), 1u);
  EXPECT_EQ(scope.frees(), scope.allocations());
}

TEST(DenseQpAlloc, SolveDoesNotAllocate) {
  struct Size {
    int nv, nc;
  };
  for (const Size s : {Size{18, 40}, Size{105, 200}, Size{150, 300}}) {
    RandomQpSpec sp;
    sp.nv = s.nv;
    sp.nc = s.nc;
    sp.cond = 1e4;
    sp.eqFraction = 0.05;
    PlantedQp P = randomFeasibleQp(sp, 17 + s.nv);
    PlantedQp bad = P;
    std::mt19937_64 rng(4);
    makeInfeasible(bad.qp, bad.xStar, 0, rng);
    DenseQp nanQp = P.qp;
    nanQp.g(0) = NAN;
    QpOptions tight;
    tight.maxIterations = 1;

    DenseQpSolver solver(s.nv, s.nc), limited(s.nv, s.nc, tight);
    QpSolution sol(s.nv, s.nc);
    QpStatus cold{}, warm{}, infeasible{}, invalid{}, limit{};
    tubempc::testing::AllocationScope scope;
    cold = solver.solve(P.qp, sol);
    warm = solver.solve(P.qp, sol);
    infeasible = solver.solve(bad.qp, sol);
    invalid = solver.solve(nanQp, sol);
    limit = limited.solve(P.qp, sol);
    solver.setWarmStart(sol);
    const std::size_t allocs = scope.allocations(), frees = scope.frees();
    EXPECT_EQ(cold, QpStatus::Optimal);
    EXPECT_EQ(warm, QpStatus::Optimal);
    EXPECT_EQ(infeasible, QpStatus::Infeasible);
    EXPECT_EQ(invalid, QpStatus::InvalidInput);
    EXPECT_EQ(limit, QpStatus::IterationLimit);
    EXPECT_EQ(allocs, 0u) << s.nv << "x" << s.nc;
    EXPECT_EQ(frees, 0u) << s.nv << "x" << s.nc;
  }
}
