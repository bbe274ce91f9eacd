// Random feasible QPs: KKT residuals, agreement with the planted optimum, warm starts.
#include <gtest/gtest.h>

#include "qp/random_qp.hpp"
#include "tubempc/qp/qp_solver.hpp"

using namespace tubempc;
using namespace tubempc::qptest;

namespace {

struct Size {
  int nv, nc;
};
constexpr Size kSizes[] = {{2, 3}, {5, 8}, {18, 40}, {30, 60}, {60, 100}, {105, 200}};
constexpr double kConds[] = {1.0, 1e2, 1e4, 1e6, 1e8};
constexpr double kKktTol = 1e-9;

RandomQpSpec specFor(Size s, double cond, std::uint64_t seed) {
  RandomQpSpec sp;
  sp.nv = s.nv;
  sp.nc = s.nc;
  sp.cond = cond;
  // Vary the structure with the seed: equality share, active share, bound share.
  sp.eqFraction = 0.05 * static_cast<double>(seed % 4);
  sp.activeFraction = 0.1 + 0.15 * static_cast<double>(seed % 3);
  sp.boundFraction = seed % 5 == 0 ? 0.0 : 0.8;
  return sp;
}

}  // namespace

TEST(DenseQpRandom, FeasibleProblemsSatisfyKkt) {
  int count = 0;
  double worst = 0;
  for (const Size s : kSizes) {
    DenseQpSolver solver(s.nv, s.nc);
    QpSolution sol(s.nv, s.nc);
    for (const double cond : kConds) {
      for (std::uint64_t seed = 1; seed <= 12; ++seed) {
        const std::uint64_t id =
            1000003ULL * s.nv + 7919ULL * seed + static_cast<int>(std::log10(cond));
        const PlantedQp P = randomFeasibleQp(specFor(s, cond, seed), id);
        solver.clearWarmStart();
        const QpStatus st = solver.solve(P.qp, sol);
        ASSERT_EQ(st, QpStatus::Optimal)
            << s.nv << "x" << s.nc << " cond " << cond << " seed " << seed << ": " << to_string(st);
        const Kkt k = kktResiduals(P.qp, sol);
        EXPECT_LT(k.stationarity, kKktTol)
            << s.nv << "x" << s.nc << " cond " << cond << " seed " << seed;
        EXPECT_LT(k.primal, kKktTol) << s.nv << "x" << s.nc << " cond " << cond << " seed " << seed;
        EXPECT_LT(k.dual, kKktTol) << s.nv << "x" << s.nc << " cond " << cond << " seed " << seed;
        EXPECT_LT(k.complementarity, kKktTol)
            << s.nv << "x" << s.nc << " cond " << cond << " seed " << seed;
        worst = std::max(worst, k.worst());
        // The planted point is the unique optimum: same objective, and the same x where H
        // is well enough conditioned for x itself to be well determined.
        const double fStar = objective(P.qp, P.xStar), f = objective(P.qp, sol.x);
        EXPECT_NEAR(f, fStar, 1e-9 * (1 + std::abs(fStar)) + 1e-12 * cond);
        if (cond <= 1e4) {
          EXPECT_LT((sol.x - P.xStar).norm(), 1e-7 * (1 + P.xStar.norm()));
        }
        EXPECT_EQ(sol.info.status, QpStatus::Optimal);
        ++count;
      }
    }
  }
  EXPECT_GE(count, 300);
  RecordProperty("worst_scaled_kkt", std::to_string(worst));
  std::printf("[ info ] %d feasible QPs, worst scaled KKT residual %.2e\n", count, worst);
}

TEST(DenseQpRandom, SolverInfoResidualsAreSmall) {
  const PlantedQp P = randomFeasibleQp(specFor({18, 40}, 1e3, 3), 42);
  DenseQpSolver solver(18, 40);
  QpSolution sol(18, 40);
  ASSERT_EQ(solver.solve(P.qp, sol), QpStatus::Optimal);
  EXPECT_LT(sol.info.stationarity, 1e-10);
  EXPECT_LT(sol.info.primalResidual, 1e-10);
  EXPECT_EQ(sol.info.dualResidual, 0.0);
  EXPECT_LT(sol.info.complementarity, 1e-10);
  EXPECT_GT(sol.info.activeCount, 0);
  EXPECT_EQ(solver.info().iterations, sol.info.iterations);
}

TEST(DenseQpRandom, WarmStartSameSolutionFewerIterations) {
  int cold = 0, warmSame = 0, warmPerturbed = 0, coldPerturbed = 0, n = 0;
  for (const Size s : kSizes) {
    DenseQpSolver solver(s.nv, s.nc), fresh(s.nv, s.nc);
    QpSolution a(s.nv, s.nc), b(s.nv, s.nc), c(s.nv, s.nc);
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      PlantedQp P = randomFeasibleQp(specFor(s, 1e3, seed), 77 * seed + s.nv);
      solver.clearWarmStart();
      ASSERT_EQ(solver.solve(P.qp, a), QpStatus::Optimal);
      EXPECT_EQ(a.info.warmStartCount, 0);
      // Same problem again: the stored active set is optimal, so no steps are needed.
      ASSERT_EQ(solver.solve(P.qp, b), QpStatus::Optimal);
      EXPECT_LT((a.x - b.x).norm(), 1e-9 * (1 + a.x.norm()));
      EXPECT_EQ(b.info.iterations, 0);
      EXPECT_EQ(a.boundSet, b.boundSet);
      EXPECT_EQ(a.constrSet, b.constrSet);
      cold += a.info.iterations;
      warmSame += b.info.iterations;
      // A nearby problem (the next MPC sample): warm from the last set vs cold.
      std::mt19937_64 rng(seed);
      std::normal_distribution<double> N(0.0, 1.0);
      for (int i = 0; i < s.nv; ++i) P.qp.g(i) += 1e-3 * N(rng) * (1 + std::abs(P.qp.g(i)));
      ASSERT_EQ(solver.solve(P.qp, b), QpStatus::Optimal);
      fresh.clearWarmStart();
      ASSERT_EQ(fresh.solve(P.qp, c), QpStatus::Optimal);
      EXPECT_LT((b.x - c.x).norm(), 1e-8 * (1 + c.x.norm()));
      EXPECT_LT(kktResiduals(P.qp, b).worst(), kKktTol);
      warmPerturbed += b.info.iterations;
      coldPerturbed += c.info.iterations;
      ++n;
    }
  }
  std::printf("[ info ] %d QPs: iterations cold %d, warm same %d; perturbed cold %d, warm %d\n", n,
              cold, warmSame, coldPerturbed, warmPerturbed);
  EXPECT_GT(cold, 0);
  EXPECT_EQ(warmSame, 0);
  EXPECT_LT(warmPerturbed, coldPerturbed / 2);
}

TEST(DenseQpRandom, SetWarmStartFromOtherSolution) {
  const PlantedQp P = randomFeasibleQp(specFor({30, 60}, 10.0, 2), 9);
  DenseQpSolver a(30, 60), b(30, 60);
  QpSolution sa(30, 60), sb(30, 60);
  ASSERT_EQ(a.solve(P.qp, sa), QpStatus::Optimal);
  b.setWarmStart(sa);
  ASSERT_TRUE(b.hasWarmStart());
  ASSERT_EQ(b.solve(P.qp, sb), QpStatus::Optimal);
  EXPECT_EQ(sb.info.iterations, 0);
  EXPECT_LT((sa.x - sb.x).norm(), 1e-10 * (1 + sa.x.norm()));
  // Warm start switched off in the options: always cold.
  QpOptions o;
  o.warmStart = false;
  b.setOptions(o);
  ASSERT_EQ(b.solve(P.qp, sb), QpStatus::Optimal);
  EXPECT_EQ(sb.info.warmStartCount, 0);
  EXPECT_EQ(sb.info.iterations, sa.info.iterations);
}

TEST(DenseQpRandom, BadWarmStartStillOptimal) {
  // A warm set with wrong sides and constraints that are not active: the solver drops what
  // is not dual feasible and still ends at the optimum.
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const PlantedQp P = randomFeasibleQp(specFor({18, 40}, 1e2, seed), 500 + seed);
    DenseQpSolver solver(18, 40), ref(18, 40);
    QpSolution guess(18, 40), s(18, 40), r(18, 40);
    std::mt19937_64 rng(seed);
    for (auto& a : guess.boundSet) a = static_cast<ActiveSide>(rng() % 3);
    for (auto& a : guess.constrSet) a = static_cast<ActiveSide>(rng() % 3);
    solver.setWarmStart(guess);
    ASSERT_EQ(solver.solve(P.qp, s), QpStatus::Optimal) << seed;
    ASSERT_EQ(ref.solve(P.qp, r), QpStatus::Optimal) << seed;
    EXPECT_LT((s.x - r.x).norm(), 1e-9 * (1 + r.x.norm())) << seed;
    EXPECT_LT(kktResiduals(P.qp, s).worst(), kKktTol) << seed;
  }
}
