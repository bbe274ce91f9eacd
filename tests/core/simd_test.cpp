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

// One stage of the RK4 sensitivities in one call against the row products, the additions of
// F_u and the stage sums written out (bitwise: the same operations per element).
// Stage 3 in place (out == X) and out of place (X read only, out written), both bitwise.
TEST(Simd, Rk4SensitivityStageEqualsTheLoopsBitwise) {
  std::mt19937 rng(5);
  for (bool inPlace : {true, false})
    for (int n : {1, 2, 10, 17})
      for (int nu : {0, 1, 4})
        for (int stage = 0; stage < 4; ++stage) {
          const int nz = n + nu;
          std::vector<int> rowBegin(n), rowEnd(n), cols, uBegin(n + 1), uCols;
          for (int r = 0; r < n; ++r) {
            rowBegin[r] = static_cast<int>(cols.size());
            const int ne = static_cast<int>(rng() % 5);  // 0..4 entries, rows of 1, 2 inline
            for (int e = 0; e < ne; ++e) cols.push_back(static_cast<int>(rng() % n));
            rowEnd[r] = static_cast<int>(cols.size());
            uBegin[r] = static_cast<int>(uCols.size());
            for (int j = 0; j < nu; ++j)
              if (rng() % 2) uCols.push_back(n + j);
          }
          uBegin[n] = static_cast<int>(uCols.size());
          const auto vals = randomVector(rng, static_cast<int>(cols.size()));
          const auto J = randomVector(rng, n * nz);
          const auto Xs = randomVector(rng, n * nz);
          auto a = randomVector(rng, n * nz), X = randomVector(rng, n * nz);
          auto aRef = a, XRef = X;
          const auto X0 = X;
          std::vector<double> outOfPlace(n * nz, 0.0);
          double* out = inPlace ? X.data() : outOfPlace.data();
          std::vector<double> dk(n * nz), next(n * nz, 0.0), nextRef(n * nz, 0.0);
          const double ch = 0.05, h6 = 0.1 / 6.0;
          simd::Rk4StageArgs s{stage,
                               n,
                               nz,
                               rowBegin.data(),
                               rowEnd.data(),
                               cols.data(),
                               vals.data(),
                               uBegin.data(),
                               uCols.data(),
                               J.data(),
                               n,
                               Xs.data(),
                               dk.data(),
                               a.data(),
                               X.data(),
                               next.data(),
                               ch,
                               h6,
                               out};
          simd::rk4SensitivityStage(s);
          for (int r = 0; r < n; ++r)
            for (int j = 0; j < nz; ++j) {
              double d = 0.0;
              for (int e = rowBegin[r]; e < rowEnd[r]; ++e) d += vals[e] * Xs[cols[e] * nz + j];
              for (int e = uBegin[r]; e < uBegin[r + 1]; ++e)
                if (uCols[e] == j) d += J[j * n + r];
              const int i = r * nz + j;
              if (stage == 0) {
                aRef[i] = d;
                nextRef[i] = XRef[i] + ch * d;
              } else if (stage < 3) {
                aRef[i] += 2.0 * d;
                nextRef[i] = XRef[i] + ch * d;
              } else {
                aRef[i] += d;
                XRef[i] += h6 * aRef[i];
              }
            }
          ASSERT_EQ(0, std::memcmp(a.data(), aRef.data(), a.size() * sizeof(double))) << n << nu;
          const std::vector<double>& result = inPlace || stage < 3 ? X : outOfPlace;
          ASSERT_EQ(0, std::memcmp(result.data(), XRef.data(), X.size() * sizeof(double)))
              << n << nu << inPlace;
          if (!inPlace)  // X only read
            ASSERT_EQ(0, std::memcmp(X.data(), X0.data(), X.size() * sizeof(double))) << n << nu;
          ASSERT_EQ(0, std::memcmp(next.data(), nextRef.data(), next.size() * sizeof(double)));
        }
}
