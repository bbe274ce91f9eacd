#include "tubempc/tube/shape_kernel.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

using namespace tubempc;

namespace {
// The kernel against its contract's plain loops, bitwise, on a random sparse A - G K whose G
// rows are formed from A and K (rhs) or read from a full Acl (the Jacobian's terms), at sizes
// with a compile-time body (5, 10) and past them (the run-time body: 13, 17).
void checkSize(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int nu = 2;
  std::vector<double> A(n * n), K(nu * n), G(n * nu, 0.0), Acl, Q(n * n), Om(n * n);
  std::vector<double> bwb(n * (n + 1) / 2);
  for (double& x : K) x = u(rng);
  for (double& x : bwb) x = u(rng);
  for (int j = 0; j < n; ++j)
    for (int i = j; i < n; ++i) {
      Q[j * n + i] = Q[i * n + j] = u(rng);
      Om[j * n + i] = Om[i * n + j] = u(rng);
    }
  G[(n - 1) + 0 * n] = 0.7;  // rows n-1 (input 0) and n-2 (inputs 0 and 1)
  G[(n - 2) + 0 * n] = -0.3;
  G[(n - 2) + 1 * n] = 1.1;
  std::vector<int> rowStart(n + 1, 0), off, gStart(n + 1, 0), gInput;
  std::vector<double> gValue;
  bool gRow[32] = {};
  for (int r = 0; r < n; ++r) {
    for (int l = 0; l < nu; ++l)
      if (G[r + l * n] != 0.0) {
        gInput.push_back(l);
        gValue.push_back(G[r + l * n]);
        gRow[r] = true;
      }
    gStart[r + 1] = static_cast<int>(gInput.size());
    for (int j = 0; j < n; ++j) {
      const bool nz = gRow[r] || (r + j) % 3 != 1;
      A[j * n + r] = nz ? u(rng) : 0.0;
      if (nz) off.push_back(j * n);
    }
    rowStart[r + 1] = static_cast<int>(off.size());
  }
  Acl = A;
  for (int l = 0; l < nu; ++l)
    for (int r = 0; r < n; ++r)
      if (G[r + l * n] != 0.0)
        for (int j = 0; j < n; ++j) Acl[j * n + r] -= G[r + l * n] * K[l * n + j];
  const double lambda = 0.3, kappa = 1.7, c = 1.0 / lambda + 1.0 / kappa;
  // The reference: P = (Acl Q)^T over the entries in order, then vech Phi.
  std::vector<double> P(n * n, 0.0), ref(n * (n + 1) / 2);
  for (int r = 0; r < n; ++r)
    for (int e = rowStart[r]; e < rowStart[r + 1]; ++e)
      for (int t = 0; t < n; ++t) P[r * n + t] += Acl[off[e] + r] * Q[off[e] + t];
  for (int r = 0, k = 0; r < n; ++r)
    for (int s = r; s < n; ++s, ++k) {
      double e = P[r * n + s] + P[s * n + r];
      e += c * Q[r * n + s];
      e += lambda * bwb[k];
      e += kappa * Om[r * n + s];
      ref[k] = e;
    }
  for (int fromK = 0; fromK < 2; ++fromK) {
    std::vector<double> work(2 * n * n + n), out(n * (n + 1) / 2, -7.0);
    shape_kernel::ShapeArgs a;
    a.n = n;
    a.rowStart = rowStart.data();
    a.off = off.data();
    a.gRow = gRow;
    a.aclA = A.data();  // rows outside G: A's
    if (fromK) {        // G's rows formed from A and K (rhs)
      a.K = K.data();
      a.gStart = gStart.data();
      a.gInput = gInput.data();
      a.gValue = gValue.data();
    } else {  // read from Acl (the Jacobian's terms)
      a.aclG = Acl.data();
    }
    a.Q = Q.data();
    a.Om = Om.data();
    a.bwb = bwb.data();
    a.c = c;
    a.lambda = lambda;
    a.kappa = kappa;
    a.work = work.data();
    a.out = out.data();
    shape_kernel::shapeRate(a);
    for (int k = 0; k < n * (n + 1) / 2; ++k)
      EXPECT_EQ(out[k], ref[k]) << n << " " << k << " " << fromK;
  }
}
}  // namespace

TEST(ShapeKernel, BitwiseThePlainLoopsAtFixedAndRunTimeSizes) {
  for (int n : {5, 10, 13, 17}) checkSize(n, 40 + n);
}
