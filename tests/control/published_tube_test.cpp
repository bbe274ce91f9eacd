// The published tube's invariant-set segment (control/published_tube.hpp) and the containment
// gauge that decides when a tube may carry it (core/ellipsoid.hpp): after tEnd() the tube
// answers with the set and its law, for every later t, and only a gauge <= 1 proves
// containment (checked against samples of the inner ellipsoid, and shown able to fail).
#include "tubempc/control/published_tube.hpp"

#include <gtest/gtest.h>

#include <random>

#include "alloc_counter.hpp"
#include "test_util.hpp"
#include "tubempc/core/ellipsoid.hpp"

using namespace tubempc;

namespace {

// A tube of 2 intervals of 4 segments from t0 = 1 (dt 0.5), centre (1 + k, 0), u_x 0.5.
PublishedTube<2, 1> twoIntervalTube() {
  constexpr int nx = 2, nu = 1;
  PublishedTube<nx, nu> tube(2, 4);
  tube.reset(1.0, 0.5, 2, 0, 7);
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j <= 4; ++j) {
      auto& s = tube.sample(k, j);
      s.q = Vec<nx>(1.0 + k, 0.0);
      s.ux = Vec<nu>(0.5);
      s.M = Mat<nu, nu>::Constant(0.01);
      tube.shape(k, j) = 0.1 * Mat<nx, nx>::Identity();
    }
  return tube;
}

}  // namespace

TEST(ContainmentGauge, AtMostOneProvesContainmentAndLargerValuesOccur) {
  constexpr int n = 3;
  std::mt19937_64 rng(4);
  std::normal_distribution<double> g(0, 1);
  int inside = 0, outside = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Mat<n, n> Q2 = tubempc::testing::randomSpd<n>(rng, 0.05, 2.0);
    const Mat<n, n> Q1 = tubempc::testing::randomSpd<n>(rng, 0.002, 0.1);
    Vec<n> q1;
    for (int i = 0; i < n; ++i) q1(i) = 0.3 * g(rng);
    const Vec<n> q2 = Vec<n>::Zero();
    const Eigen::LLT<Mat<n, n>> l2(Q2);
    const double gauge = containmentGauge<n>(q1, Q1, q2, l2);
    ASSERT_TRUE(std::isfinite(gauge));
    if (gauge > 1.0) {
      ++outside;
      continue;
    }
    ++inside;
    const Mat<n, n> L1 = ellipsoidFactor<n>(Q1);
    for (int s = 0; s < 200; ++s) {
      const Vec<n> x = sampleBoundary<n>(q1, L1, rng);
      ASSERT_LE((x - q2).dot(l2.solve(x - q2)), 1.0 + 1e-12) << "trial " << trial;
    }
  }
  EXPECT_GT(inside, 20);
  EXPECT_GT(outside, 20);
  // Concentric: exact, sqrt of the largest eigenvalue of Q2^-1 Q1.
  const Mat<n, n> I = Mat<n, n>::Identity();
  EXPECT_NEAR(
      containmentGauge<n>(Vec<n>::Zero(), 0.25 * I, Vec<n>::Zero(), Eigen::LLT<Mat<n, n>>(I)), 0.5,
      1e-12);
  EXPECT_EQ(containmentGauge<n>(Vec<n>::Constant(NAN), I, Vec<n>::Zero(), Eigen::LLT<Mat<n, n>>(I)),
            INFINITY);
  // The high level evaluates it after every certification: it must not allocate.
  const Eigen::LLT<Mat<n, n>> l(I);
  const Mat<n, n> Q1 = 0.2 * I;
  const Vec<n> q1 = Vec<n>::Constant(0.1), q2 = Vec<n>::Zero();
  double sink = 0;
  const tubempc::testing::AllocationScope scope;
  for (int i = 0; i < 10; ++i) sink += containmentGauge<n>(q1, Q1, q2, l);
  EXPECT_EQ(scope.heapCalls(), 0u);
  EXPECT_GT(sink, 0.0);
}

TEST(PublishedTube, TheInvariantSetCoversEveryInstantAfterTheTube) {
  constexpr int nx = 2, nu = 1;
  PublishedTube<2, 1> tube = twoIntervalTube();
  EXPECT_FALSE(tube.endless());
  EXPECT_FALSE(tube.covers(2.5));
  FeedbackSample<nx, nu> set;
  set.q = Vec<nx>(3.0, 0.0);
  set.ux = Vec<nu>(-0.2);
  set.M = Mat<nu, nu>::Constant(0.04);
  const Mat<nx, nx> Qset = 4.0 * Mat<nx, nx>::Identity();
  ASSERT_TRUE(tube.setTerminal(set, Qset, 2));
  EXPECT_TRUE(tube.endless());
  for (double t : {2.0 + 1e-9, 2.5, 1e6}) {
    EXPECT_TRUE(tube.covers(t)) << t;
    EXPECT_TRUE(tube.inTerminal(t)) << t;
    Vec<nx> q;
    Mat<nx, nx> Q;
    tube.tubeAt(t, q, Q);
    EXPECT_EQ(q, set.q);
    EXPECT_EQ(Q, Qset);
    FeedbackSample<nx, nu> s;
    tube.at(t, s);
    EXPECT_EQ(s.ux, set.ux);
  }
  EXPECT_FALSE(tube.inTerminal(2.0 - 1e-6));  // the tube's own last segment
  EXPECT_TRUE(tube.inTerminal(2.0));          // a hold from tEnd() runs in the set
  EXPECT_FALSE(tube.covers(0.5));             // before t0: nothing
  // The input envelope of a window that reaches into the set includes the set's law.
  Vec<nu> lo, hi;
  tube.inputEnvelope(1.5, 3.0, lo, hi);
  EXPECT_NEAR(lo(0), -0.4, 1e-12);
  EXPECT_NEAR(hi(0), 0.6, 1e-12);
  tube.inputEnvelope(2.5, 3.0, lo, hi);
  EXPECT_NEAR(lo(0), -0.4, 1e-12);
  EXPECT_NEAR(hi(0), 0.0, 1e-12);
  // A new tube starts without the set.
  ASSERT_TRUE(tube.reset(5.0, 0.5, 2, 0, 8));
  EXPECT_FALSE(tube.endless());
  EXPECT_FALSE(tube.covers(6.5));
  // The set replaces a backup tail: it follows the horizon.
  PublishedTube<nx, nu> tailed(2, 4, 3, 2);
  ASSERT_TRUE(tailed.reset(0.0, 0.5, 2, 3, 9));
  EXPECT_DOUBLE_EQ(tailed.tEnd(), 2.5);
  EXPECT_FALSE(tailed.setTerminal(set, Qset, 1));  // inside the horizon: refused
  EXPECT_FALSE(tailed.setTerminal(set, Qset, 6));  // past the tail: refused
  EXPECT_FALSE(tailed.endless());
  ASSERT_TRUE(tailed.setTerminal(set, Qset, 2));
  EXPECT_DOUBLE_EQ(tailed.tEnd(), 1.0);
  EXPECT_TRUE(tailed.inTerminal(1.5));
  // Or after part of the tail: the tail's first two intervals stay, the set follows them.
  ASSERT_TRUE(tailed.reset(0.0, 0.5, 2, 3, 10));
  ASSERT_TRUE(tailed.setTerminal(set, Qset, 4));
  EXPECT_DOUBLE_EQ(tailed.tEnd(), 2.0);
  EXPECT_FALSE(tailed.inTerminal(1.9));
  EXPECT_TRUE(tailed.inTerminal(2.0));
  EXPECT_TRUE(tailed.covers(1e6));
}

// The exit check of every fine step (sim/closed_loop.hpp): the ratio and its gradient agree
// with an independent factorisation of the interpolated shape, +inf where that shape is not
// positive definite, and no allocation.
TEST(PublishedTube, RatioAgreesWithAnIndependentSolveAndFlagsIndefiniteShapes) {
  constexpr int nx = 4, nu = 1;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01(0, 1);
  PublishedTube<nx, nu> tube(1, 2);
  ASSERT_TRUE(tube.reset(0.0, 1.0, 1, 0, 1));
  for (int j = 0; j <= 2; ++j) {
    auto& s = tube.sample(0, j);
    for (int i = 0; i < nx; ++i) s.q(i) = 0.1 * n01(rng);
    s.ux.setZero();
    s.M.setZero();
    tube.shape(0, j) = tubempc::testing::randomSpd<nx>(rng, 0.01, 1.0);
  }
  for (int trial = 0; trial < 50; ++trial) {
    const double t = trial / 49.0;
    Vec<nx> x, g, q;
    for (int i = 0; i < nx; ++i) x(i) = n01(rng);
    Mat<nx, nx> Q;
    tube.tubeAt(t, q, Q);
    const Vec<nx> ref = Eigen::LDLT<Mat<nx, nx>>(Q).solve(x - q);
    const double r = tube.ratio(t, x, g);
    EXPECT_NEAR(r, (x - q).dot(ref), 1e-12 * (x - q).dot(ref)) << t;
    EXPECT_LE((g - ref).norm(), 1e-12 * ref.norm()) << t;
  }
  // An indefinite shape (a negative eigenvalue at the second node) is no tube at all.
  tube.shape(0, 1) = -tube.shape(0, 1);
  Vec<nx> g;
  EXPECT_EQ(tube.ratio(0.5, Vec<nx>::Zero(), g), INFINITY);
  EXPECT_EQ(g, Vec<nx>::Zero());
  double sink = 0;
  const tubempc::testing::AllocationScope scope;
  for (int i = 0; i < 10; ++i) sink += tube.ratio(0.1 * i, Vec<nx>::Ones(), g);
  EXPECT_EQ(scope.heapCalls(), 0u);
  EXPECT_GT(sink, 0.0);
}

// A fast step at an interval boundary holds its input until the next step, so the law it gets
// must be the new interval's, also when the fine grid's t lands a few ulps short of the
// boundary (n h against t0 + k dt): the centre follows the new u_x from the boundary on.
TEST(PublishedTube, AHoldFromAnIntervalBoundaryGetsTheNewIntervalsLaw) {
  constexpr int nx = 2, nu = 1;
  PublishedTube<nx, nu> tube(3, 4, 2, 2);
  const double t0 = 50.02, dt = 0.2;
  ASSERT_TRUE(tube.reset(t0, dt, 3, 2, 1));
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j <= tube.perInterval(k); ++j) {
      auto& s = tube.sample(k, j);
      s.q = Vec<nx>(1.0, 0.0);  // continuous across the boundaries, as certification writes it
      s.ux = Vec<nu>(0.1 * k);
      s.M = Mat<nu, nu>::Constant(0.01);
      tube.shape(k, j) = 0.1 * Mat<nx, nx>::Identity();
    }
  FeedbackSample<nx, nu> s;
  Vec<nx> g;
  const Vec<nx> x(1.1, 0.0);
  for (int k = 1; k < 5; ++k) {
    const double b = t0 + k * dt;
    for (double t : {std::nextafter(std::nextafter(b, 0.0), 0.0), b, std::nextafter(b, 1e9)}) {
      tube.at(t, s);
      EXPECT_EQ(s.ux(0), 0.1 * k) << "boundary " << k << ", t - b = " << t - b;
      EXPECT_NEAR(tube.ratio(t, x, g), 0.1, 1e-12);
    }
    tube.at(b - 1e-6, s);  // a microsecond before it: still the old interval
    EXPECT_EQ(s.ux(0), 0.1 * (k - 1)) << "boundary " << k;
  }
  // The fine grid's own instants (sim/closed_loop.hpp): a tube published at the sample
  // 2500000 h (h = 2e-5) after the delay 1000 h, whose tail starts after 3 intervals; the
  // fine step 2531000 h falls 7e-15 short of that start, and its hold is the tail's.
  const double h = 2e-5, tp = 2500000 * h + 1000 * h, tn = 2531000 * h;
  ASSERT_TRUE(tube.reset(tp, dt, 3, 2, 2));
  ASSERT_LT(tn, tube.tailStart());
  ASSERT_GT(tn, tube.tailStart() - 1e-12);
  tube.at(tn, s);
  EXPECT_EQ(s.ux(0), 0.1 * 3);
}

// A tube that does not end inside the invariant set may carry the set and its law for after
// its end (setRecovery): the tube no longer covers t (no guarantee), a state inside the set
// gets the set's law (which keeps it there), one outside the last sample's, and a new tube
// drops the set.
TEST(PublishedTube, AfterItsEndATubeCarryingTheSetHoldsAStateInsideItWithItsLaw) {
  constexpr int nx = 2, nu = 1;
  PublishedTube<2, 1> tube = twoIntervalTube();
  FeedbackSample<nx, nu> set, s;
  set.q = Vec<nx>(3.0, 0.0);
  set.ux = Vec<nu>(-0.2);
  set.M = Mat<nu, nu>::Constant(0.04);
  const Mat<nx, nx> Qset = 4.0 * Mat<nx, nx>::Identity();
  Vec<nx> g;
  EXPECT_EQ(tube.setRatio(Vec<nx>(3.0, 0.0), g), INFINITY);  // none carried yet
  tube.at(2.5, s);
  EXPECT_EQ(s.ux(0), 0.5);  // past the end without the set: the last sample, held
  EXPECT_FALSE(tube.recovering(2.5));
  tube.setRecovery(set, Qset);
  EXPECT_FALSE(tube.endless());
  EXPECT_FALSE(tube.covers(2.5));  // no guarantee after the end
  EXPECT_FALSE(tube.recovering(1.9));
  EXPECT_TRUE(tube.recovering(2.0));
  EXPECT_TRUE(tube.recovering(1e6));
  Vec<nu> u;
  tube.feedback(1.9, Vec<nx>(3.0, 0.0), u, s);  // before the end: the tube's law
  EXPECT_EQ(u(0), 0.5);
  tube.feedback(2.5, Vec<nx>(3.5, 0.0), u, s);  // after it, inside the set: the set's
  EXPECT_EQ(u(0), set.ux(0));
  tube.feedback(2.5, Vec<nx>(6.0, 0.0), u, s);  // outside: the last sample's, no promise
  EXPECT_EQ(u(0), 0.5);
  EXPECT_NEAR(tube.setRatio(Vec<nx>(4.0, 0.0), g), 0.25, 1e-15);
  EXPECT_NEAR(g(0), 0.25, 1e-15);
  EXPECT_GT(tube.setRatio(Vec<nx>(6.0, 0.0), g), 1.0);
  ASSERT_TRUE(tube.reset(5.0, 0.5, 2, 0, 8));
  EXPECT_FALSE(tube.recovering(7.0));
  EXPECT_EQ(tube.setRatio(Vec<nx>(3.0, 0.0), g), INFINITY);
}

// The layout: the horizon and the tail's first interval on the fine grid, the rest of the
// tail on its own; every sample has its own slot, and a shorter horizon fits the capacity.
TEST(PublishedTube, TheTailsFirstIntervalIsOnTheHorizonsGrid) {
  constexpr int nx = 1, nu = 1;
  PublishedTube<nx, nu> tube(3, 5, 4, 2);
  for (int horizon : {3, 2}) {
    ASSERT_TRUE(tube.reset(0.0, 1.0, horizon, 4, 1));
    EXPECT_EQ(tube.perInterval(horizon - 1), 5);
    EXPECT_EQ(tube.perInterval(horizon), 5);
    EXPECT_EQ(tube.perInterval(horizon + 1), 2);
    double v = 0;
    for (int k = 0; k < tube.intervals(); ++k)
      for (int j = 0; j <= tube.perInterval(k); ++j) tube.sample(k, j).q(0) = ++v;
    v = 0;
    for (int k = 0; k < tube.intervals(); ++k)
      for (int j = 0; j <= tube.perInterval(k); ++j)
        ASSERT_EQ(tube.sample(k, j).q(0), ++v) << horizon << ": " << k << "," << j;
  }
}
