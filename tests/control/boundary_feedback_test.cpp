#include "tubempc/control/boundary_feedback.hpp"

#include <gtest/gtest.h>

#include <array>

#include "alloc_counter.hpp"
#include "quadrotor/quadrotor.hpp"
#include "test_util.hpp"
#include "tubempc/integrator/rk4.hpp"
#include "tubempc/sim/plant.hpp"
#include "tubempc/tube/heuristics.hpp"

using namespace tubempc;

namespace {
// A random tube sample of the quadrotor whose gain is scaled so that (7) holds exactly
// at its tightest input: the worst case for "mu stays in U".
struct Sample {
  Quadrotor m;
  Vec<10> q;
  Mat<10, 10> Q;
  Vec<3> ux;
  Mat<3, 10> K;
  FeedbackSample<10, 3> fs;

  explicit Sample(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < 10; ++i) q(i) = u(rng);
    Q = tubempc::testing::randomSpd<10>(rng, 1e-6, 1e-1);
    const auto& U = m.system().U;
    for (int i = 0; i < 3; ++i)
      ux(i) = 0.5 * (U.lo(i) + U.hi(i)) + 0.3 * u(rng) * (U.hi(i) - U.lo(i));
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 10; ++j) K(i, j) = u(rng);
    K *= maxAlpha<10, 3>(U, ux, K, Q);  // (7) active
    EXPECT_LE((tightenedBoundViolation<10, 3>(U, ux, K, Q)), 1e-12);
    EXPECT_TRUE((prepareFeedback<10, 3>(q, Q, ux, K, m.system().G, fs)));
  }
};
}  // namespace

TEST(BoundaryFeedback, StaysInTheInputBoxForAnyState) {
  std::mt19937_64 rng(21);
  for (int t = 0; t < 200; ++t) {
    Sample s(rng);
    const auto& U = s.m.system().U;
    const Mat<10, 10> L = ellipsoidFactor<10>(s.Q);
    for (int k = 0; k < 200; ++k) {
      // Inside, on the boundary, and far outside the tube.
      const double scale = k % 3 == 0 ? 1.0 : (k % 3 == 1 ? 0.3 : 1e3);
      const Vec<10> x = s.q + scale * L * sampleUnitSphere<10>(rng);
      Vec<3> u;
      const MuStatus st = mu<10, 3>(s.fs, x, u);
      ASSERT_TRUE(u.allFinite());
      for (int i = 0; i < 3; ++i) {
        ASSERT_LE(u(i), U.hi(i) + 1e-12);
        ASSERT_GE(u(i), U.lo(i) - 1e-12);
      }
      if (st == MuStatus::Boundary) {
        // On the boundary of E(u_x, K Q K^T).
        const Vec<3> d = u - s.ux;
        EXPECT_NEAR(d.dot(s.fs.M.ldlt().solve(d)), 1.0, 1e-8);
      }
    }
  }
}

TEST(BoundaryFeedback, DecreasesTheTubeRatioAtLeastAsFastAsTheLinearLaw) {
  // d/dt (x-q)^T Q^-1 (x-q) has the input term 2 c^T (u - u_x); mu minimises it over
  // E(u_x, K Q K^T), which contains the linear law's u_x - K (x - q) inside the tube.
  std::mt19937_64 rng(22);
  for (int t = 0; t < 100; ++t) {
    Sample s(rng);
    const Mat<10, 10> L = ellipsoidFactor<10>(s.Q);
    for (int k = 0; k < 50; ++k) {
      const Vec<10> x = s.q + L * sampleUnitBall<10>(rng);
      Vec<3> u;
      mu<10, 3>(s.fs, x, u);
      const Vec<3> c = s.fs.GtQinv * (x - s.q);
      const Vec<3> ulin = s.ux - s.K * (x - s.q);
      EXPECT_LE(c.dot(u - s.ux), c.dot(ulin - s.ux) + 1e-12);
    }
  }
}

TEST(BoundaryFeedback, EqualsCentreInputOnTheWholeSubspaceWhereCVanishes) {
  // c = G^T Q^-1 (x - q) = 0 for x - q = Q n with G^T n = 0: not only at x = q.
  std::mt19937_64 rng(23);
  Sample s(rng);
  const auto& G = s.m.system().G;
  for (int j : {0, 1, 2, 3, 4, 6}) {  // rows of G that are zero
    ASSERT_EQ(G.row(j).norm(), 0.0);
    for (double a : {1e-8, 1e-3, 1.0, 1e3}) {
      const Vec<10> x = s.q + a * s.Q.col(j);
      Vec<3> u;
      EXPECT_EQ((mu<10, 3>(s.fs, x, u)), MuStatus::Centre) << "direction " << j << " scale " << a;
      EXPECT_EQ((u - s.ux).norm(), 0.0);
    }
  }
  Vec<3> u;
  EXPECT_EQ((mu<10, 3>(s.fs, s.q, u)), MuStatus::Centre);
  EXPECT_EQ((mu<10, 3>(s.fs, (s.q + s.Q.col(8)).eval(), u)), MuStatus::Boundary);
}

TEST(BoundaryFeedback, NonFiniteStateGivesTheCentreInputNotNaN) {
  std::mt19937_64 rng(24);
  Sample s(rng);
  Vec<10> x = s.q;
  x(3) = NAN;
  Vec<3> u;
  EXPECT_EQ((mu<10, 3>(s.fs, x, u)), MuStatus::InvalidState);
  EXPECT_TRUE(u.allFinite());
  EXPECT_EQ((u - s.ux).norm(), 0.0);
  x(3) = INFINITY;
  EXPECT_EQ((mu<10, 3>(s.fs, x, u)), MuStatus::InvalidState);
}

TEST(BoundaryFeedback, FiniteCheckFindsEveryNonFiniteEntry) {
  // The certification's and the law's finiteness test (feedback_detail::allFinite): every
  // position, both infinities and NaN; the extreme finite values pass.
  std::array<double, 65> x;
  for (double v : {0.0, -0.0, 1e-310, -1e308, 1.7976931348623157e308}) {
    x.fill(v);
    EXPECT_TRUE(feedback_detail::allFinite<65>(x.data())) << v;
  }
  for (int i = 0; i < 65; ++i)
    for (double bad : {double(NAN), double(INFINITY), -double(INFINITY)}) {
      x.fill(0.5);
      x[static_cast<std::size_t>(i)] = bad;
      EXPECT_FALSE(feedback_detail::allFinite<65>(x.data())) << i << " " << bad;
    }
}

TEST(BoundaryFeedback, RefusesAnIndefiniteShape) {
  std::mt19937_64 rng(25);
  Sample s(rng);
  Mat<10, 10> Q = s.Q;
  Q(4, 4) = -1.0;
  FeedbackSample<10, 3> fs;
  EXPECT_FALSE((prepareFeedback<10, 3>(s.q, Q, s.ux, s.K, s.m.system().G, fs)));
}

TEST(BoundaryFeedback, MuAndThePlantStepAllocateNothing) {
  std::mt19937_64 rng(26);
  Sample s(rng);
  Vec<10> x = s.q + 0.5 * s.Q.col(8) / std::sqrt(s.Q(8, 8));
  const Vec<3> w(0.05, -0.1, 0.2);
  Vec<3> u;
  double acc = 0.0;
  tubempc::testing::AllocationScope scope;
  for (int k = 0; k < 1000; ++k) {
    mu<10, 3>(s.fs, x, u);
    plantStep(s.m, x, u, w, 2e-5);
    acc += u.sum();
  }
  EXPECT_EQ(scope.heapCalls(), 0u);
  EXPECT_TRUE(std::isfinite(acc));
}
