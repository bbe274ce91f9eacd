// Random primal-infeasible QPs (planted by four mechanisms) must all be reported Infeasible.
#include <gtest/gtest.h>

#include "qp/random_qp.hpp"
#include "tubempc/qp/qp_solver.hpp"

using namespace tubempc;
using namespace tubempc::qptest;

TEST(DenseQpInfeasible, RandomInfeasibleProblemsDetected) {
  struct Size {
    int nv, nc;
  };
  const Size sizes[] = {{3, 4}, {8, 12}, {18, 40}, {40, 80}, {105, 200}};
  const double conds[] = {1.0, 1e3, 1e6, 1e8};
  int count = 0, byMode[4] = {0, 0, 0, 0};
  for (const Size s : sizes) {
    DenseQpSolver solver(s.nv, s.nc);
    QpSolution sol(s.nv, s.nc);
    for (const double cond : conds) {
      for (std::uint64_t seed = 1; seed <= 16; ++seed) {
        RandomQpSpec sp;
        sp.nv = s.nv;
        sp.nc = s.nc;
        sp.cond = cond;
        sp.eqFraction = 0.05 * static_cast<double>(seed % 3);
        sp.activeFraction = 0.2;
        const std::uint64_t id =
            31337ULL * s.nv + 101ULL * seed + static_cast<int>(std::log10(cond));
        PlantedQp P = randomFeasibleQp(sp, id);
        std::mt19937_64 rng(id);
        const int mode = static_cast<int>(seed % 4);
        makeInfeasible(P.qp, P.xStar, mode, rng);
        // Alternate cold and warm solves: a stale warm set must not hide infeasibility.
        if (seed % 2) solver.clearWarmStart();
        const QpStatus st = solver.solve(P.qp, sol);
        EXPECT_EQ(st, QpStatus::Infeasible) << s.nv << "x" << s.nc << " cond " << cond << " seed "
                                            << seed << " mode " << mode << ": " << to_string(st);
        EXPECT_EQ(sol.info.status, st);
        ++count;
        ++byMode[mode];
      }
    }
  }
  std::printf("[ info ] %d infeasible QPs (modes %d/%d/%d/%d)\n", count, byMode[0], byMode[1],
              byMode[2], byMode[3]);
  EXPECT_GE(count, 300);
}

TEST(DenseQpInfeasible, CrossedBoundsAreInfeasible) {
  DenseQp qp(2, 1);
  qp.H.setIdentity();
  qp.lb << 1.0, -INFINITY;
  qp.ub << 0.0, INFINITY;
  DenseQpSolver solver(2, 1);
  QpSolution sol(2, 1);
  EXPECT_EQ(solver.solve(qp, sol), QpStatus::Infeasible);
  qp.lb(0) = 0.0;
  qp.A << 1.0, 1.0;
  qp.lbA(0) = INFINITY;  // a lower bound of +inf can never hold
  EXPECT_EQ(solver.solve(qp, sol), QpStatus::Infeasible);
}

TEST(DenseQpInfeasible, InfeasibleDoesNotOverwriteWarmStart) {
  RandomQpSpec sp;
  sp.nv = 18;
  sp.nc = 40;
  PlantedQp P = randomFeasibleQp(sp, 5);
  DenseQpSolver solver(18, 40);
  QpSolution sol(18, 40);
  ASSERT_EQ(solver.solve(P.qp, sol), QpStatus::Optimal);
  PlantedQp bad = P;
  std::mt19937_64 rng(1);
  makeInfeasible(bad.qp, bad.xStar, 0, rng);
  EXPECT_EQ(solver.solve(bad.qp, sol), QpStatus::Infeasible);
  ASSERT_EQ(solver.solve(P.qp, sol), QpStatus::Optimal);
  EXPECT_EQ(sol.info.iterations, 0);  // still warm from the last Optimal solve
}
