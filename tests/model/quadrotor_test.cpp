#include "tubempc/model/quadrotor.hpp"

#include <gtest/gtest.h>

#include "tubempc/model/derivatives.hpp"

using namespace tubempc;

TEST(Quadrotor, HoverIsEquilibrium) {
  Quadrotor m;
  Vec<10> x = Vec<10>::Zero();
  x(0) = 1.0;
  Vec<10> xdot;
  evalRhs(m, x, m.hoverInput(), Vec<3>::Zero().eval(), xdot);
  EXPECT_LT(xdot.norm(), 1e-12);
}
