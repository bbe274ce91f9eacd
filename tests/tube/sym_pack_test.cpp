#include "tubempc/tube/sym_pack.hpp"

#include <gtest/gtest.h>

#include <random>

#include "test_util.hpp"

using namespace tubempc;

TEST(SymPack, RoundTripAndOrder) {
  std::mt19937_64 rng(1);
  const Mat<10, 10> Q = tubempc::testing::randomSpd<10>(rng, 1e-3, 1.0);
  const Vec<55> v = packSym<10>(Q);
  EXPECT_EQ(v(0), Q(0, 0));
  EXPECT_EQ(v(1), Q(0, 1));
  EXPECT_EQ(v(10), Q(1, 1));
  EXPECT_EQ(v(54), Q(9, 9));
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) EXPECT_EQ(v(symIndex(10, i, j)), Q(i, j));
  Mat<10, 10> R;
  unpackSym<10>(v, R);
  EXPECT_EQ((R - Q).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(symSize(10), 55);
  static_assert(symIndex(3, 2, 2) == 5 && symIndex(3, 1, 0) == 1);
}
