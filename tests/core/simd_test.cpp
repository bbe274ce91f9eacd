// The multi-versioned kernel (core/simd.hpp) against the plain loop it replaces: bitwise
// equal for every length and entry count (the clones may not fuse or re-associate), on the
// clone this CPU picks.
#include "tubempc/core/simd.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "alloc_counter.hpp"

using namespace tubempc;

namespace {

std::vector<double> randomVector(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  std::vector<double> v(static_cast<std::size_t>(n));
  for (auto& x : v) x = d(rng) * std::ldexp(1.0, static_cast<int>(d(rng) * 20));
  return v;
}

}  // namespace

TEST(Simd, SparseRowProductEqualsOneAxpyPerEntryBitwise) {
  std::mt19937 rng(11);
  for (int n : {0, 1, 7, 8, 13, 31, 32, 33, 100, 141})
    for (int ne : {0, 1, 3, 11}) {
      const int ld = n + 3, rows = 12;
      const auto X = randomVector(rng, rows * ld);
      const auto vals = randomVector(rng, ne);
      std::vector<int> cols(static_cast<std::size_t>(ne));
      for (int e = 0; e < ne; ++e) cols[e] = static_cast<int>(rng() % rows);
      std::vector<double> d(static_cast<std::size_t>(n) + 1, -7.0), ref(d.size(), 0.0);
      ref[n] = -7.0;
      simd::sparseRowProduct(n, ne, vals.data(), cols.data(), X.data(), ld, d.data());
      for (int e = 0; e < ne; ++e)
        for (int j = 0; j < n; ++j) ref[j] += vals[e] * X[cols[e] * ld + j];
      ASSERT_EQ(0, std::memcmp(d.data(), ref.data(), d.size() * sizeof(double)))
          << n << " " << ne;  // d[n] untouched too
    }
}

TEST(Simd, ReportsTheCloneAndAllocatesNothing) {
  const std::string isa = simd::isa();
  EXPECT_TRUE(isa == "avx2" || isa == "sse2" || isa == "scalar") << isa;
  std::vector<double> X(300, 1.0), d(100, 0.0);
  const int cols[2] = {0, 2};
  const double vals[2] = {0.5, 2.0};
  tubempc::testing::AllocationScope scope;
  simd::sparseRowProduct(100, 2, vals, cols, X.data(), 100, d.data());
  EXPECT_EQ(scope.heapCalls(), 0u);
  EXPECT_EQ(d[99], 2.5);
}
