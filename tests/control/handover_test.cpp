// The delay-safe hand-over (control/handover.hpp, docs/handover.md): interval arithmetic
// encloses every function value, the motion enclosure holds every simulated trajectory
// (and a box for half the delay does not: the check can fail), the fused ellipsoid holds
// the intersection, and in closed loop with a delay every tube holds the state at hand-over.
#include "tubempc/control/handover.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "quadrotor/quadrotor.hpp"
#include "tubempc/core/ellipsoid.hpp"
#include "tubempc/sim/plant.hpp"

using namespace tubempc;

namespace {

constexpr int nx = Quadrotor::nx, nu = Quadrotor::nu, nw = Quadrotor::nw;

Interval randomInterval(std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> u(lo, hi);
  const double a = u(rng), b = u(rng);
  return {std::min(a, b), std::max(a, b)};
}

double pointIn(std::mt19937_64& rng, const Interval& a) {
  return std::uniform_real_distribution<double>(a.lo, a.hi)(rng);
}

// Every value of op over points of the argument intervals lies in op over the intervals.
template <class F, class G>
void expectEncloses(F iop, G dop, double lo, double hi, int binary) {
  std::mt19937_64 rng(3);
  for (int i = 0; i < 2000; ++i) {
    const Interval a = randomInterval(rng, lo, hi), b = randomInterval(rng, lo, hi);
    const Interval r = binary ? iop(a, b) : iop(a, a);
    for (int s = 0; s < 20; ++s) {
      const double x = pointIn(rng, a), y = pointIn(rng, b);
      const double v = binary ? dop(x, y) : dop(x, x);
      ASSERT_TRUE(r.lo <= v && v <= r.hi)
          << "[" << a.lo << "," << a.hi << "] -> [" << r.lo << "," << r.hi << "] misses " << v;
    }
  }
}

}  // namespace

TEST(Interval, EnclosesEveryValueOfEachOperation) {
  expectEncloses([](Interval a, Interval b) { return a + b; },
                 [](double x, double y) { return x + y; }, -3, 3, 1);
  expectEncloses([](Interval a, Interval b) { return a - b; },
                 [](double x, double y) { return x - y; }, -3, 3, 1);
  expectEncloses([](Interval a, Interval b) { return a * b; },
                 [](double x, double y) { return x * y; }, -3, 3, 1);
  expectEncloses([](Interval a, Interval b) { return a / b; },
                 [](double x, double y) { return x / y; }, 0.1, 3, 1);
  expectEncloses([](Interval a, Interval) { return tan(a); },
                 [](double x, double) { return std::tan(x); }, -1.5, 1.5, 0);
  expectEncloses([](Interval a, Interval) { return sin(a); },
                 [](double x, double) { return std::sin(x); }, -7, 7, 0);
  expectEncloses([](Interval a, Interval) { return cos(a); },
                 [](double x, double) { return std::cos(x); }, -7, 7, 0);
  expectEncloses([](Interval a, Interval) { return exp(a); },
                 [](double x, double) { return std::exp(x); }, -5, 5, 0);
  expectEncloses([](Interval a, Interval) { return sqrt(a); },
                 [](double x, double) { return std::sqrt(x); }, 0, 9, 0);
  expectEncloses([](Interval a, Interval) { return square(a); },
                 [](double x, double) { return x * x; }, -3, 3, 0);
}

TEST(Interval, RoundsOutwardAndRefusesPoles) {
  const Interval third = Interval(1.0) / Interval(3.0);
  EXPECT_LT(third.lo, third.hi);  // 1/3 is no double: the enclosure must have width
  EXPECT_LE(third.lo * 3.0, 1.0);
  EXPECT_FALSE(tan(Interval(1.0, 2.0)).valid());  // contains pi/2
  EXPECT_FALSE((Interval(1.0) / Interval(-1.0, 1.0)).valid());
  EXPECT_TRUE(tan(Interval(-1.5, 1.5)).valid());
  const Interval s = sin(Interval(0.0, 4.0));
  EXPECT_EQ(s.hi, 1.0);  // pi/2 inside
  EXPECT_LT(s.lo, std::sin(4.0));
}

// The branch-free nextUp/nextDown are std::nextafter toward +-inf for every kind of double (the
// signed zeros, subnormals, the largest finite, the infinities, NaN), and valid() refuses
// exactly the infinite, NaN and reversed intervals.
TEST(Interval, NextUpIsNextafterAndValidRefusesNonFiniteEnds) {
  using interval_detail::nextDown;
  using interval_detail::nextUp;
  const double dmin = std::numeric_limits<double>::denorm_min();
  const double big = std::numeric_limits<double>::max();
  std::vector<double> xs = {0.0,     -0.0,   dmin, -dmin,    2 * dmin, -2 * dmin, 1e-310,
                            -1e-310, 1.0,    -1.0, 0.5,      -0.5,     big,       -big,
                            1e300,   -1e300, 3.14, -2.71828, INFINITY, -INFINITY};
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> e(-300, 300), s(-1, 1);
  for (int i = 0; i < 2000; ++i) xs.push_back(s(rng) * std::pow(10.0, e(rng)));
  auto same = [](double a, double b) {
    return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
  };
  for (double x : xs) {
    EXPECT_TRUE(same(nextUp(x), std::nextafter(x, INFINITY))) << x;
    EXPECT_TRUE(same(nextDown(x), std::nextafter(x, -INFINITY))) << x;
  }
  EXPECT_TRUE(std::isnan(nextUp(NAN)));
  EXPECT_TRUE(std::isnan(nextDown(NAN)));
  EXPECT_TRUE(Interval(-big, big).valid());
  EXPECT_TRUE(Interval(2.0, 2.0).valid());
  for (const Interval& bad :
       {Interval(-INFINITY, 0.0), Interval(0.0, INFINITY), Interval(1.0, 0.0), Interval(NAN, 1.0),
        Interval(0.0, NAN), Interval(INFINITY, INFINITY), Interval(-INFINITY, -INFINITY)}) {
    EXPECT_FALSE(bad.valid()) << bad.lo << " " << bad.hi;
    EXPECT_FALSE((bad * Interval(1.0, 2.0)).valid());  // invalid stays invalid
    EXPECT_FALSE((Interval(2.0) * bad).valid());
  }
}

// sin skips its extremum search between neighbouring extrema; the result must be bitwise that of
// the full search (reference below: the two divisions and ceil calls for every interval), on
// random intervals and on ends next to the extrema, where a wrong skip would drop a +-1.
TEST(Interval, SinBetweenExtremaIsBitwiseTheFullSearch) {
  auto reference = [](Interval a) {
    const double lo = a.lo, hi = a.hi;
    if (!(hi - lo < 2 * std::numbers::pi)) return Interval(-1.0, 1.0);
    Interval r = Interval::out(std::min(std::sin(lo), std::sin(hi)),
                               std::max(std::sin(lo), std::sin(hi)), 2);
    auto hits = [&](double phase) {
      const double k = std::ceil((lo - phase) / (2 * std::numbers::pi));
      return phase + 2 * std::numbers::pi * k <= hi;
    };
    if (hits(std::numbers::pi / 2) || r.hi > 1.0) r.hi = 1.0;
    if (hits(-std::numbers::pi / 2) || r.lo < -1.0) r.lo = -1.0;
    return r;
  };
  std::vector<Interval> xs;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> c(-8, 8), w(0, 3);
  for (int i = 0; i < 20000; ++i) {
    const double m = c(rng), h = std::pow(w(rng), 3) / 9;
    xs.emplace_back(m - h, m + h);
  }
  const double edges[] = {-std::numbers::pi / 2, std::numbers::pi / 2, 3 * std::numbers::pi / 2,
                          -std::numbers::pi / 2 + 2 * std::numbers::pi};
  for (double e : edges)
    for (double d : {0.0, 1e-300, 1e-16, 1e-12, 1e-8, 1e-7, 5e-7, 1e-5, 1e-4, 5e-4, 1e-2, 0.1})
      for (double x : {e - d, e + d, std::nextafter(e, 10.0), std::nextafter(e, -10.0)}) {
        xs.emplace_back(x, x);
        xs.emplace_back(x, x + 0.5);
        xs.emplace_back(x - 0.5, x);
        xs.emplace_back(x - d, x + d);
      }
  int withExtremum = 0;
  for (const Interval& a : xs) {
    const Interval r = sin(a), q = reference(a);
    ASSERT_EQ(std::bit_cast<std::uint64_t>(r.lo), std::bit_cast<std::uint64_t>(q.lo)) << a.lo;
    ASSERT_EQ(std::bit_cast<std::uint64_t>(r.hi), std::bit_cast<std::uint64_t>(q.hi)) << a.hi;
    withExtremum += q.hi == 1.0 || q.lo == -1.0;
  }
  EXPECT_GT(withExtremum, 1000);  // the sample reaches extrema, not only monotone pieces
}

namespace {

// Simulates x' = f(x, w) + G u from x0 over [0, d] with random piecewise-constant inputs in
// the box U and disturbances in W, and returns the largest excess of the path over `path`
// and of x(d) over `end` (<= 0: inside).
struct Escape {
  double path = -INFINITY, end = -INFINITY;
};
double excess(const Box<nx>& b, const Vec<nx>& x) {
  return std::max((b.lo - x).maxCoeff(), (x - b.hi).maxCoeff());
}
Escape simulate(const Quadrotor& m, const Vec<nx>& x0, double d, const Box<nu>& U,
                const Box<nx>& path, const Box<nx>& end, std::mt19937_64& rng) {
  const auto& W = m.system().W;
  const Mat<nw, nw> L = ellipsoidFactor<nw>(W.Q);
  std::uniform_real_distribution<double> uni(0, 1);
  Escape e;
  Vec<nx> x = x0;
  const int steps = 200;
  const double h = d / steps;
  Vec<nu> u;
  Vec<nw> w;
  for (int s = 0; s < steps; ++s) {
    if (s % 20 == 0) {  // corners of U (extreme inputs push hardest) and W's boundary
      for (int i = 0; i < nu; ++i) u(i) = uni(rng) < 0.5 ? U.lo(i) : U.hi(i);
      w = sampleBoundary<nw>(W.q, L, rng);
    }
    e.path = std::max(e.path, excess(path, x));
    plantStep(m, x, u, w, h);
  }
  e.path = std::max(e.path, excess(path, x));
  e.end = excess(end, x);
  return e;
}

}  // namespace

TEST(Handover, MotionEnclosureHoldsEverySimulatedPath) {
  const Quadrotor m;
  const auto& sys = m.system();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> s(-1, 1);
  double worstPath = -INFINITY, worstEnd = -INFINITY, worstHalf = -INFINITY;
  int cases = 0;
  for (double d : {0.005, 0.025, 0.05, 0.1}) {
    for (int c = 0; c < 10; ++c) {
      Vec<nx> x0;
      for (int i = 0; i < nx; ++i) x0(i) = 2 * s(rng);
      x0(6) = 0.3 * s(rng);  // pitch and roll well inside (-pi/2, pi/2)
      x0(7) = 0.3 * s(rng);
      Box<nu> U{sys.U.lo, sys.U.hi};
      if (c % 2) {  // a narrower input envelope, as the active tube gives
        U.lo = sys.U.lo + 0.3 * (sys.U.hi - sys.U.lo);
        U.hi = sys.U.hi - 0.4 * (sys.U.hi - sys.U.lo);
      }
      Box<nx> path, end, half, halfEnd;
      ASSERT_TRUE(encloseMotion(m, x0, d, U, path, end));
      ASSERT_TRUE(encloseMotion(m, x0, d / 2, U, half, halfEnd));
      EXPECT_TRUE(path.contains(end));
      for (int r = 0; r < 20; ++r) {
        const Escape e = simulate(m, x0, d, U, path, end, rng);
        worstPath = std::max(worstPath, e.path);
        worstEnd = std::max(worstEnd, e.end);
        worstHalf = std::max(worstHalf, simulate(m, x0, d, U, half, halfEnd, rng).end);
        ++cases;
      }
    }
  }
  EXPECT_LE(worstPath, 1e-12);
  EXPECT_LE(worstEnd, 1e-12);
  // The check can fail: the enclosure of half the delay misses where the state goes.
  EXPECT_GT(worstHalf, 1e-6);
  RecordProperty("cases", cases);
}

TEST(Handover, BoxEllipsoidHoldsTheBoxCorners) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  for (int c = 0; c < 200; ++c) {
    Vec<nx> r;
    for (int i = 0; i < nx; ++i) r(i) = u(rng) < 0.2 ? 0.0 : u(rng);
    const Mat<nx, nx> Q = boxEllipsoid<nx>(r, 1e-12);
    const Eigen::LLT<Mat<nx, nx>> llt(Q);
    ASSERT_EQ(llt.info(), Eigen::Success);
    double worst = 0;
    for (int k = 0; k < 64; ++k) {
      Vec<nx> corner;
      for (int i = 0; i < nx; ++i) corner(i) = (u(rng) < 0.5 ? -1 : 1) * r(i);
      worst = std::max(worst, corner.dot(llt.solve(corner)));
    }
    EXPECT_LE(worst, 1.0 + 1e-12);
    // ... and no diagonal ellipsoid of smaller trace does: shrinking it lets a corner out.
    const Mat<nx, nx> Qs = 0.99 * Q;
    Vec<nx> all = r;  // the corner with every sign +
    EXPECT_GT(all.dot(Eigen::LLT<Mat<nx, nx>>(Qs).solve(all)), 1.0);
  }
}

TEST(Handover, FusedEllipsoidHoldsTheIntersectionAndIsNoLarger) {
  constexpr int n = 4;
  std::mt19937_64 rng(9);
  std::normal_distribution<double> g(0, 1);
  int tested = 0, disjoint = 0;
  for (int trial = 0; trial < 100; ++trial) {
    Mat<n, n> A1, A2;
    for (int i = 0; i < n * n; ++i) {
      A1.data()[i] = g(rng);
      A2.data()[i] = g(rng);
    }
    const Mat<n, n> Q1 = A1 * A1.transpose() + 0.1 * Mat<n, n>::Identity();
    const Mat<n, n> Q2 = A2 * A2.transpose() + 0.1 * Mat<n, n>::Identity();
    Vec<n> c1 = Vec<n>::Zero(), c2;
    for (int i = 0; i < n; ++i) c2(i) = 0.5 * g(rng);
    Vec<n> c;
    Mat<n, n> Q;
    const Mat<n, n> L1 = ellipsoidFactor<n>(Q1);
    const Eigen::LLT<Mat<n, n>> l2(Q2);
    if (!fuseEllipsoids<n>(c1, Q1, c2, Q2, c, Q)) {
      // Random pairs may be disjoint: then no point of E1 lies in E2.
      ++disjoint;
      for (int s = 0; s < 20000; ++s) {
        const Vec<n> x = sampleInside<n>(c1, L1, rng);
        ASSERT_GT((x - c2).dot(l2.solve(x - c2)), 1.0) << "trial " << trial;
      }
      continue;
    }
    EXPECT_LE(Q.trace(), std::min(Q1.trace(), Q2.trace()) * (1 + 1e-12));
    const Eigen::LLT<Mat<n, n>> l(Q);
    for (int s = 0; s < 500; ++s) {
      const Vec<n> x = sampleInside<n>(c1, L1, rng);
      if ((x - c2).dot(l2.solve(x - c2)) > 1) continue;
      ++tested;
      ASSERT_LE((x - c).dot(l.solve(x - c)), 1.0 + 1e-9);
    }
  }
  EXPECT_GT(tested, 1000);
  EXPECT_LE(disjoint, 5);
  // Disjoint ellipsoids have no fused set.
  Vec<n> c;
  Mat<n, n> Q;
  EXPECT_FALSE(fuseEllipsoids<n>(Vec<n>::Zero(), Mat<n, n>::Identity(), Vec<n>::Constant(5),
                                 Mat<n, n>::Identity(), c, Q));
}
