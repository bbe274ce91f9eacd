// The multi-versioned kernels (core/simd.hpp) against the plain loops they replace: bitwise
// equal for every length and offset (the clones may not fuse or re-associate), on the clone
// this CPU picks.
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

TEST(Simd, KernelsEqualThePlainLoopsBitwise) {
  std::mt19937 rng(7);
  for (int n = 0; n <= 70; ++n)
    for (int off = 0; off < 3; ++off) {  // unaligned starts too
      const auto x = randomVector(rng, n + off), z = randomVector(rng, n + off);
      const auto y0 = randomVector(rng, n + off);
      const double a = 0.3 + n * 1e-3;
      auto y = y0, ref = y0;
      simd::axpy(n, a, x.data() + off, y.data() + off);
      for (int i = 0; i < n; ++i) ref[off + i] += a * x[off + i];
      ASSERT_EQ(0, std::memcmp(y.data(), ref.data(), y.size() * sizeof(double))) << n;
      auto w = y0;
      simd::addScaled(n, x.data() + off, a, z.data() + off, w.data() + off);
      for (int i = 0; i < n; ++i) ref[off + i] = x[off + i] + a * z[off + i];
      for (int i = 0; i < off; ++i) ref[i] = y0[i];
      ASSERT_EQ(0, std::memcmp(w.data() + off, ref.data() + off, n * sizeof(double))) << n;
      // In place (y = x): the documented aliasing.
      auto v = x;
      simd::addScaled(n, v.data() + off, a, z.data() + off, v.data() + off);
      ASSERT_EQ(0, std::memcmp(v.data() + off, ref.data() + off, n * sizeof(double))) << n;
    }
}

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
  std::vector<double> x(100, 1.0), y(100, 2.0);
  tubempc::testing::AllocationScope scope;
  simd::axpy(100, 0.5, x.data(), y.data());
  simd::addScaled(100, x.data(), 0.5, y.data(), y.data());
  EXPECT_EQ(scope.heapCalls(), 0u);
  EXPECT_EQ(y[99], 1.0 + 0.5 * 2.5);
}
