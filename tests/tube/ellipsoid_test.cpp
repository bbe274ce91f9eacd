#include "tubempc/core/ellipsoid.hpp"

#include <gtest/gtest.h>

#include "test_util.hpp"

using namespace tubempc;

TEST(Ellipsoid, SupportFunctionIsAttainedOnTheBoundary) {
  std::mt19937_64 rng(2);
  Ellipsoid<4> e;
  e.q << 1, -2, 0.5, 3;
  e.Q = tubempc::testing::randomSpd<4>(rng, 0.01, 4.0);
  const Mat<4, 4> L = ellipsoidFactor<4>(e.Q);
  for (int t = 0; t < 20; ++t) {
    const Vec<4> c = sampleUnitSphere<4>(rng);
    const double h = support(e, c);
    double best = -INFINITY;
    for (int s = 0; s < 20000; ++s) best = std::max(best, c.dot(sampleBoundary<4>(e.q, L, rng)));
    EXPECT_LE(best, h + 1e-12);
    EXPECT_GT(best, h - 0.05 * std::sqrt(c.dot(e.Q * c)));
    // The maximiser q + Q c / sqrt(c^T Q c) is on the boundary and attains h.
    const Vec<4> xs = e.q + e.Q * c / std::sqrt(c.dot(e.Q * c));
    EXPECT_NEAR(c.dot(xs), h, 1e-12);
    EXPECT_NEAR(ellipsoidRatio(e, xs), 1.0, 1e-12);
  }
}

TEST(Ellipsoid, SamplesLieInsideAndOnTheBoundaryAndAreUniform) {
  std::mt19937_64 rng(3);
  Ellipsoid<3> e;
  e.q << 0.5, 0, -1;
  e.Q = tubempc::testing::randomSpd<3>(rng, 0.1, 2.0);
  const Mat<3, 3> L = ellipsoidFactor<3>(e.Q);
  EXPECT_LT((L * L.transpose() - e.Q).cwiseAbs().maxCoeff(), 1e-12);
  int innerHalf = 0;
  const int n = 40000;
  for (int s = 0; s < n; ++s) {
    const Vec<3> x = sampleInside<3>(e.q, L, rng);
    const double r = ellipsoidRatio(e, x);
    EXPECT_LE(r, 1.0 + 1e-12);
    if (std::sqrt(r) <= 0.5) ++innerHalf;
    EXPECT_NEAR(ellipsoidRatio(e, sampleBoundary<3>(e.q, L, rng)), 1.0, 1e-12);
  }
  // Uniform by volume: the ellipsoid scaled by 1/2 holds 1/8 of the samples.
  EXPECT_NEAR(static_cast<double>(innerHalf) / n, 0.125, 0.01);
  EXPECT_TRUE(contains(e, e.q));
  EXPECT_FALSE(contains(e, (e.q + 2.0 * L.col(0)).eval()));
}

TEST(Ellipsoid, DegenerateShapeHasNoInterior) {
  Ellipsoid<2> e;
  e.Q << 1, 0, 0, 0;
  EXPECT_EQ(ellipsoidRatio(e, Vec<2>(0.1, 0.0)), INFINITY);
  std::mt19937_64 rng(4);
  const Vec<2> x = sampleInside<2>(e.q, ellipsoidFactor<2>(e.Q), rng);
  EXPECT_NEAR(x(1), 0.0, 1e-12);  // samples of a flat set stay in it
}
