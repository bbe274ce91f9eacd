// A problem's fixed pattern of [F_x F_u] (OcpProblem::dynamicsSparsity, ocp/ocp.hpp) changes
// how the integrator finds the nonzeros of F_x, not what it computes: the same QP, bit for
// bit, as the scanning integrator; nothing allocated; a pattern that misses a nonzero is
// detected and the scan takes over.
#include <gtest/gtest.h>

#include <random>

#include "alloc_counter.hpp"
#include "cart_model.hpp"
#include "tubempc/ocp/ce_ocp.hpp"
#include "tubempc/rti/rti_solver.hpp"

using namespace tubempc;
using tubempc::testing::Cart;

namespace {
// The cart's certainty-equivalent problem (tests/cart_model.hpp; f_x has a structural zero)
// with a pattern: the union of the nonzeros of [F_x F_u] at random points (or that union less
// one entry, a wrong pattern).
struct PatternedCe : CeOcp<Cart> {
  PatternedCe(const Cart& m, const CeOcpSettings& s, bool dropOne) : CeOcp<Cart>(m, s) {
    const int nx = dims().nx, nu = dims().nu;
    pattern = MatXX::Zero(nx, nx + nu);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> U(-1.0, 1.0);
    VecX x(nx), u(nu), xd(nx);
    MatXX J(nx, nx + nu);
    for (int i = 0; i < 20; ++i) {
      for (int j = 0; j < nx; ++j) x(j) = U(rng);
      for (int j = 0; j < nu; ++j) u(j) = U(rng);
      J.setZero();
      EXPECT_TRUE(dynamics(x, u, xd, &J));
      pattern = pattern.cwiseMax((J.array() != 0).cast<double>().matrix());
    }
    if (dropOne)  // the first nonzero of F_x
      for (int c = 0; c < nx; ++c)
        for (int r = 0; r < nx; ++r)
          if (pattern(r, c) != 0) {
            pattern(r, c) = 0;
            return;
          }
  }
  const MatXX& dynamicsSparsity() const { return pattern; }
  MatXX pattern;
};

// prepare + feedback from x0 with the shift between them, `n` times.
template <class P>
void run(RtiSolver<P>& rti, const VecX& x0, int n) {
  for (int i = 0; i < n; ++i) {
    ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
    ASSERT_EQ(rti.feedback(x0), RtiStatus::Ok);
    rti.shift();
  }
}

class RtiPattern : public ::testing::Test {
 protected:
  Cart m;
  CeOcpSettings s = tubempc::testing::cartCeSettings();
  const VecX x0 = VecX::Zero(2);
  std::vector<VecX> u0 = std::vector<VecX>(s.N, VecX(s.uref));
};
}  // namespace

TEST_F(RtiPattern, SameQpAsTheScanBitForBitAndNoAllocation) {
  CeOcp<Cart> plain(m, s);
  PatternedCe patterned(m, s, false);
  RtiSolver<CeOcp<Cart>> a(plain);
  RtiSolver<PatternedCe> b(patterned);
  ASSERT_TRUE(a.setControls(x0, u0));
  ASSERT_TRUE(b.setControls(x0, u0));
  run(a, x0, 4);
  run(b, x0, 1);  // warm-up, as in ce_rti_test.cpp
  {
    tubempc::testing::AllocationScope scope;
    run(b, x0, 3);
    EXPECT_EQ(scope.heapCalls(), 0u);
  }
  EXPECT_EQ(a.qp().H, b.qp().H);
  EXPECT_EQ(a.qp().g, b.qp().g);
  EXPECT_EQ(a.qp().A, b.qp().A);
  EXPECT_EQ(a.qp().lbA, b.qp().lbA);
  EXPECT_EQ(a.qp().ubA, b.qp().ubA);
  for (int k = 0; k < s.N; ++k) EXPECT_EQ(a.controls()[k], b.controls()[k]);
}

TEST_F(RtiPattern, AMissingNonzeroFallsBackToTheScan) {
  CeOcp<Cart> plain(m, s);
  PatternedCe wrong(m, s, true);
  RtiSolver<CeOcp<Cart>> a(plain);
  RtiSolver<PatternedCe> b(wrong);
  ASSERT_TRUE(a.setControls(x0, u0));
  ASSERT_TRUE(b.setControls(x0, u0));
  run(a, x0, 2);
  run(b, x0, 2);
  EXPECT_EQ(a.qp().H, b.qp().H);
  EXPECT_EQ(a.qp().g, b.qp().g);
  for (int k = 0; k < s.N; ++k) EXPECT_EQ(a.controls()[k], b.controls()[k]);
}
