#include "tubempc/model/dual.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace tubempc;

namespace {
// A scalar test function using every elementary operation the dual type supports.
template <class T>
T g(const T& x, const T& y) {
  using std::atan, std::cos, std::exp, std::log, std::sin, std::sqrt, std::tan, std::tanh;
  return sin(x) * cos(y) + tan(x / 3.0) - exp(0.5 * y) / (2.0 + x * x) + log(1.5 + y) +
         sqrt(2.0 + x * y) + pow(x + 3.0, 1.5) + atan(x - y) + tanh(y) - 4.0 * x + y / 7.0;
}
}  // namespace

TEST(Dual, FirstDerivativesMatchFiniteDifferences) {
  for (double x : {-0.7, 0.1, 0.9})
    for (double y : {-0.3, 0.4, 1.2}) {
      using D = Dual<double, 2>;
      const D r = g(D::variable(x, 0), D::variable(y, 1));
      const double h = 1e-6;
      EXPECT_NEAR(r.v, g(x, y), 1e-14);
      EXPECT_NEAR(r.d[0], (g(x + h, y) - g(x - h, y)) / (2 * h), 1e-8);
      EXPECT_NEAR(r.d[1], (g(x, y + h) - g(x, y - h)) / (2 * h), 1e-8);
    }
}

TEST(Dual, NestedDualsGiveSecondDerivatives) {
  using D1 = Dual<double, 2>;
  using D2 = Dual<D1, 2>;
  const double x = 0.3, y = 0.5, h = 1e-4;
  const D2 r = g(D2::variable(D1::variable(x, 0), 0), D2::variable(D1::variable(y, 1), 1));
  const double fxy =
      (g(x + h, y + h) - g(x + h, y - h) - g(x - h, y + h) + g(x - h, y - h)) / (4 * h * h);
  const double fxx = (g(x + h, y) - 2 * g(x, y) + g(x - h, y)) / (h * h);
  EXPECT_NEAR(r.d[0].d[1], fxy, 1e-6);
  EXPECT_NEAR(r.d[1].d[0], fxy, 1e-6);
  EXPECT_NEAR(r.d[0].d[0], fxx, 1e-5);
  EXPECT_NEAR(r.d[0].v, r.v.d[0], 1e-14);  // both orders of seeding agree
}

TEST(Dual, ComparisonsUseValues) {
  using D = Dual<double, 1>;
  const D a = D::variable(1.0, 0), b(2.0);
  EXPECT_TRUE(a < b);
  EXPECT_TRUE(a < 1.5);
  EXPECT_TRUE(3.0 > a);
  EXPECT_EQ(abs(D::variable(-2.0, 0)).d[0], -1.0);
  EXPECT_FALSE(isfinite(D(NAN)));
}
