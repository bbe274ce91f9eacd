// The value kernel of the tube ODE's shape rate at T = double (tube/tube_dynamics.hpp,
// shapeRateD), in two versions like core/simd.hpp: compiled for AVX2 and plain x86-64 (SSE2)
// in src/tube/shape_kernel.cpp, the version for the CPU chosen at the first call
// (docs/performance.md, "Vector units"). No fused multiply-add (the file is compiled with
// -ffp-contract=off) and no re-association: every clone returns bitwise the sums of the plain
// loops, in their order. Allocates nothing, throws nothing (real-time safe).
#pragma once

namespace tubempc::shape_kernel {

/// The operands of shapeRate(), all n x n matrices column-major with leading dimension n.
struct ShapeArgs {
  int n = 0;
  const int* rowStart = nullptr;  ///< row r of A - G K has entries rowStart[r] .. rowStart[r+1]
  const int* off = nullptr;       ///< per entry: its column j times n
  const bool* gRow = nullptr;     ///< row r is a row of G with a nonzero (all n entries)
  const double* aclA = nullptr;   ///< rows of A - G K outside G's rows (A itself)
  /// G's rows of A - G K: read from aclG where K is null, else formed as A(r, j) - G(r, l)
  /// K(l, j) from aclA and K (row-major, nu x n) for l = gInput[t], G(r, l) = gValue[t], t
  /// from gStart[r] to gStart[r + 1] in that order.
  const double* aclG = nullptr;
  const double* K = nullptr;
  const int* gStart = nullptr;
  const int* gInput = nullptr;
  const double* gValue = nullptr;
  const double* Q = nullptr;    ///< symmetric
  const double* Om = nullptr;   ///< symmetric
  const double* bwb = nullptr;  ///< vech(B Q_w B^T), n(n+1)/2 entries
  double c = 0, lambda = 0, kappa = 0;
  double* work = nullptr;  ///< 2 n n + n scratch
  double* out = nullptr;   ///< vech Phi, n(n+1)/2 entries (packed as tube/sym_pack.hpp)
};

/// vech Phi = vech(Acl Q + Q Acl^T + c Q + lambda B Q_w B^T + kappa Omega) over the sparse
/// rows of Acl = A - G K: P = (Acl Q)^T column by column, P.col(r) = sum over row r's entries
/// (j) of Acl(r, j) Q.col(j) summed from zero in entry order, then entry (r, s), s >= r, as
/// ((P(s, r) + P(r, s)) + c Q(r, s)) + lambda vech(B Q_w B^T) + kappa Omega(r, s).
void shapeRate(const ShapeArgs& a);

}  // namespace tubempc::shape_kernel
