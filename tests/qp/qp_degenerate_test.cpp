// Degenerate and invalid inputs: redundant and duplicated rows, fixed variables, zero rows,
// unconstrained problems, NaN / non-PD input, iteration limit.
#include <gtest/gtest.h>

#include <Eigen/LU>

#include "qp/random_qp.hpp"
#include "tubempc/qp/qp_solver.hpp"

using namespace tubempc;
using namespace tubempc::qptest;

namespace {
constexpr double kTol = 1e-9;

PlantedQp planted(int nv, int nc, std::uint64_t seed, double eq = 0.1, double act = 0.3) {
  RandomQpSpec sp;
  sp.nv = nv;
  sp.nc = nc;
  sp.cond = 1e3;
  sp.eqFraction = eq;
  sp.activeFraction = act;
  return randomFeasibleQp(sp, seed);
}

void expectOptimalKkt(const DenseQp& qp, const char* what, const VecX* xRef = nullptr) {
  DenseQpSolver solver(qp.nv(), qp.nc());
  QpSolution sol(qp.nv(), qp.nc());
  const QpStatus st = solver.solve(qp, sol);
  ASSERT_EQ(st, QpStatus::Optimal) << what << ": " << to_string(st);
  const Kkt k = kktResiduals(qp, sol);
  EXPECT_LT(k.worst(), kTol) << what << " st " << k.stationarity << " pr " << k.primal << " du "
                             << k.dual << " co " << k.complementarity;
  if (xRef) {
    EXPECT_LT((sol.x - *xRef).norm(), 1e-7 * (1 + xRef->norm())) << what;
  }
}
}  // namespace

TEST(DenseQpDegenerate, DuplicatedRows) {
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    PlantedQp P = planted(18, 40, seed);
    // Rows 20..39 repeat rows 0..19 (scaled, same meaning), equalities included.
    for (int j = 0; j < 20; ++j) {
      const double sc = 1.0 + (j % 3);
      P.qp.A.row(20 + j) = sc * P.qp.A.row(j);
      P.qp.lbA(20 + j) = sc * P.qp.lbA(j);
      P.qp.ubA(20 + j) = sc * P.qp.ubA(j);
    }
    // Copies of active rows are linearly dependent on them once those are in the working
    // set; the solver must neither cycle nor call the problem infeasible.
    DenseQpSolver solver(18, 40);
    QpSolution sol(18, 40);
    ASSERT_EQ(solver.solve(P.qp, sol), QpStatus::Optimal) << seed;
    EXPECT_LT(kktResiduals(P.qp, sol).worst(), kTol) << seed;
  }
}

TEST(DenseQpDegenerate, RedundantCombinationsOfActiveRows) {
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    PlantedQp P = planted(18, 40, 100 + seed, 0.0, 0.5);
    // Row 39 := sum of rows 0..2 with bounds implied by theirs (never tighter).
    const int last = 39;
    P.qp.A.row(last) = P.qp.A.row(0) + P.qp.A.row(1) + P.qp.A.row(2);
    P.qp.lbA(last) = P.qp.lbA(0) + P.qp.lbA(1) + P.qp.lbA(2);
    P.qp.ubA(last) = P.qp.ubA(0) + P.qp.ubA(1) + P.qp.ubA(2);
    expectOptimalKkt(P.qp, "redundant combination");
  }
}

TEST(DenseQpDegenerate, DuplicatedEqualitiesAndFixedVariables) {
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    PlantedQp P = planted(18, 40, 200 + seed, 0.3, 0.2);
    // Fix three variables at x* by lb == ub and repeat them as general equality rows.
    for (int i = 0; i < 3; ++i) {
      P.qp.lb(i) = P.qp.ub(i) = P.xStar(i);
      P.qp.A.row(30 + i).setZero();
      P.qp.A(30 + i, i) = 2.0;
      P.qp.lbA(30 + i) = P.qp.ubA(30 + i) = 2.0 * P.xStar(i);
    }
    expectOptimalKkt(P.qp, "duplicated equalities");
  }
}

TEST(DenseQpDegenerate, AllVariablesFixed) {
  PlantedQp P = planted(6, 4, 7, 0.0, 0.0);
  P.qp.lb = P.xStar;
  P.qp.ub = P.xStar;
  P.qp.lbA = P.qp.A * P.xStar - VecX::Ones(4);
  P.qp.ubA.setConstant(INFINITY);
  expectOptimalKkt(P.qp, "all fixed", &P.xStar);
}

TEST(DenseQpDegenerate, MoreActiveConstraintsThanVariables) {
  // A vertex where 2 n constraints meet (n bounds plus n copies through rows): x* = 0.
  const int n = 5;
  DenseQp qp(n, n);
  qp.H.setIdentity();
  qp.g.setConstant(1.0);  // pushes every x_i below 0
  qp.lb.setZero();
  qp.A.setIdentity();
  qp.lbA.setZero();
  const VecX zero = VecX::Zero(n);
  expectOptimalKkt(qp, "overdetermined vertex", &zero);
}

TEST(DenseQpDegenerate, ZeroRowsUnconstrainedAndNoRows) {
  PlantedQp P = planted(10, 5, 9);
  P.qp.A.row(0).setZero();
  P.qp.lbA(0) = -1.0;
  P.qp.ubA(0) = 1.0;
  expectOptimalKkt(P.qp, "zero row");
  P.qp.lbA(0) = 0.5;  // 0 >= 0.5 is impossible
  DenseQpSolver solver(10, 5);
  QpSolution sol(10, 5);
  EXPECT_EQ(solver.solve(P.qp, sol), QpStatus::Infeasible);

  DenseQp free(4, 0);
  std::mt19937_64 rng(3);
  free.H = randomSpd(4, 10.0, rng);
  free.g << 1, 2, 3, 4;
  const VecX x = -free.H.partialPivLu().solve(free.g);
  expectOptimalKkt(free, "unconstrained", &x);
}

TEST(DenseQpDegenerate, WeaklyActiveConstraints) {
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    RandomQpSpec sp;
    sp.nv = 18;
    sp.nc = 40;
    sp.weakFraction = 0.8;  // most active constraints have a zero multiplier
    sp.activeFraction = 0.5;
    const PlantedQp P = randomFeasibleQp(sp, 300 + seed);
    expectOptimalKkt(P.qp, "weakly active", &P.xStar);
  }
}

TEST(DenseQpInvalid, NaNInputIsInvalid) {
  const PlantedQp P = planted(8, 10, 11);
  DenseQpSolver solver(8, 10);
  QpSolution sol(8, 10);
  ASSERT_EQ(solver.solve(P.qp, sol), QpStatus::Optimal);
  auto expectInvalid = [&](auto mutate, const char* what) {
    DenseQp qp = P.qp;
    mutate(qp);
    EXPECT_EQ(solver.solve(qp, sol), QpStatus::InvalidInput) << what;
    EXPECT_EQ(sol.info.status, QpStatus::InvalidInput) << what;
  };
  expectInvalid([](DenseQp& q) { q.H(1, 2) = NAN; }, "H upper NaN");
  expectInvalid([](DenseQp& q) { q.H(3, 3) = INFINITY; }, "H inf");
  expectInvalid([](DenseQp& q) { q.g(0) = NAN; }, "g NaN");
  expectInvalid([](DenseQp& q) { q.A(4, 5) = NAN; }, "A NaN");
  expectInvalid([](DenseQp& q) { q.lb(2) = NAN; }, "lb NaN");
  expectInvalid([](DenseQp& q) { q.ubA(9) = NAN; }, "ubA NaN");
  // A failed solve leaves the warm start of the last good one untouched.
  ASSERT_EQ(solver.solve(P.qp, sol), QpStatus::Optimal);
  EXPECT_EQ(sol.info.iterations, 0);
}

TEST(DenseQpInvalid, NonPositiveDefiniteHessian) {
  DenseQpSolver solver(3, 1);
  QpSolution sol(3, 1);
  DenseQp qp(3, 1);
  qp.H.setIdentity();
  qp.H(2, 2) = -1.0;  // indefinite
  EXPECT_EQ(solver.solve(qp, sol), QpStatus::InvalidInput);
  qp.H(2, 2) = 0.0;  // singular
  EXPECT_EQ(solver.solve(qp, sol), QpStatus::InvalidInput);
  qp.H.setZero();
  EXPECT_EQ(solver.solve(qp, sol), QpStatus::InvalidInput);
  qp.H << 1, 2, 0, 2, 1, 0, 0, 0, 1;  // positive diagonal, indefinite
  EXPECT_EQ(solver.solve(qp, sol), QpStatus::InvalidInput);
}

TEST(DenseQpInvalid, WrongSizes) {
  DenseQpSolver solver(4, 3);
  QpSolution sol(4, 3), wrongSol(4, 2);
  DenseQp wrong(4, 2), right(4, 3);
  right.H.setIdentity();
  EXPECT_EQ(solver.solve(wrong, sol), QpStatus::InvalidInput);
  EXPECT_EQ(solver.solve(right, wrongSol), QpStatus::InvalidInput);
  EXPECT_EQ(solver.solve(right, sol), QpStatus::Optimal);
}

TEST(DenseQpStatus, IterationLimit) {
  const PlantedQp P = planted(30, 60, 13, 0.0, 0.4);
  QpOptions o;
  o.maxIterations = 2;
  DenseQpSolver solver(30, 60, o);
  QpSolution sol(30, 60);
  EXPECT_EQ(solver.solve(P.qp, sol), QpStatus::IterationLimit);
  EXPECT_EQ(sol.info.status, QpStatus::IterationLimit);
  EXPECT_FALSE(solver.hasWarmStart());
  EXPECT_GT(sol.info.primalResidual, 0.0);  // flagged: the iterate is not feasible
}

TEST(DenseQpStatus, FailedKktCheckIsNumericalError) {
  // An impossible acceptance tolerance forces the final check to fail: the result must be
  // flagged, never Optimal, and must not become the warm start.
  const PlantedQp P = planted(18, 40, 21);
  QpOptions o;
  o.acceptTol = -1.0;
  DenseQpSolver solver(18, 40, o);
  QpSolution sol(18, 40);
  EXPECT_EQ(solver.solve(P.qp, sol), QpStatus::NumericalError);
  EXPECT_EQ(sol.info.status, QpStatus::NumericalError);
  EXPECT_FALSE(solver.hasWarmStart());
}

TEST(DenseQpStatus, ToString) {
  EXPECT_STREQ(to_string(QpStatus::Optimal), "Optimal");
  EXPECT_STREQ(to_string(QpStatus::Infeasible), "Infeasible");
  EXPECT_STREQ(to_string(QpStatus::IterationLimit), "IterationLimit");
  EXPECT_STREQ(to_string(QpStatus::InvalidInput), "InvalidInput");
  EXPECT_STREQ(to_string(QpStatus::NumericalError), "NumericalError");
}
