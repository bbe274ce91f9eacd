// Vector kernels that use the CPU's AVX2 unit where it has one, in the default portable
// build (docs/performance.md, "Vector units"): each is compiled for AVX2 and plain x86-64
// (SSE2), and the loader picks the clone for the CPU (function multi-versioning), so one
// binary runs everywhere and is fast where it can be. Without multi-versioning (another
// architecture, or a compiler without target_clones) they are plain loops.
// The kernels are element-wise: no fused multiply-add (compiled with -ffp-contract=off) and no
// re-association, so every clone returns bitwise the same result as the scalar loop.
// They allocate nothing and throw nothing (real-time safe).
#pragma once

namespace tubempc::simd {

/// d[j] = sum_e vals[e] X[cols[e] ld + j] for j < n, e < ne: a sparse row times the rows of a
/// row-major X (leading dimension ld). Each d[j] is summed in entry order from zero, as one
/// axpy per entry would. d must not overlap X.
void sparseRowProduct(int n, int ne, const double* vals, const int* cols, const double* X, int ld,
                      double* d);

namespace detail {
// The rows of one and two entries, with restrict parameters: they vectorise without run-time
// overlap checks; never fused (the kernels' rounding); one vector per iteration, since rows are
// short (a four-fold unroll would leave a row of 14 to the remainder loop). Always inlined, so
// that inside a multi-versioned kernel (src/core/simd.cpp) they run at its width.
#ifdef __clang__
#define TUBEMPC_SHORT_ROW \
  _Pragma("clang fp contract(off)") _Pragma("clang loop interleave_count(1)")
#else
#define TUBEMPC_SHORT_ROW
#endif
__attribute__((always_inline)) inline void sparseRow1(int n, double v0, const double* __restrict x0,
                                                      double* __restrict d) {
  TUBEMPC_SHORT_ROW
  for (int j = 0; j < n; ++j) d[j] = 0.0 + v0 * x0[j];
}
__attribute__((always_inline)) inline void sparseRow2(int n, double v0, const double* __restrict x0,
                                                      double v1, const double* __restrict x1,
                                                      double* __restrict d) {
  TUBEMPC_SHORT_ROW
  for (int j = 0; j < n; ++j) d[j] = (0.0 + v0 * x0[j]) + v1 * x1[j];
}
#undef TUBEMPC_SHORT_ROW
}  // namespace detail

/// y[j] += s x[j] for j < n, not fused; x and y must not overlap (restrict: the short loops of
/// the condensing vectorise without run-time overlap checks).
inline void axpy(int n, double s, const double* __restrict x, double* __restrict y) {
#ifdef __clang__
#pragma clang fp contract(off)
#endif
  for (int j = 0; j < n; ++j) y[j] += s * x[j];
}

/// sparseRowProduct() with rows of one or two entries summed inline (a call into the
/// multi-versioned kernel costs more than such a row on the small matrices of certainty-
/// equivalent MPC), bitwise the same sums: from zero, in entry order, not fused.
inline void sparseRowProductFew(int n, int ne, const double* vals, const int* cols, const double* X,
                                int ld, double* d) {
  if (ne > 2) {
    sparseRowProduct(n, ne, vals, cols, X, ld, d);
  } else if (ne == 2) {
    detail::sparseRow2(n, vals[0], X + static_cast<long>(cols[0]) * ld, vals[1],
                       X + static_cast<long>(cols[1]) * ld, d);
  } else if (ne == 1) {
    detail::sparseRow1(n, vals[0], X + static_cast<long>(cols[0]) * ld, d);
  } else {
    for (int j = 0; j < n; ++j) d[j] = 0.0;
  }
}

/// One RK4 stage of the sensitivities (integrator/rk4_sensitivity.hpp) in one call: for each of
/// the n rows, dk's row = the sparse row product of F_x's entries rowBegin[r]..rowEnd[r] (cols,
/// vals) with the rows of Xs (n x nz, row-major), plus F_u's entries uBegin[r]..uBegin[r + 1]
/// (columns uCols of the column-major J, leading dimension ldJ); then the stage update over the
/// whole matrices (d = dk): stage 0: a = d, next = X + ch d; stages 1, 2: a += 2 d, next = X + ch
/// d; stage 3: a += d, out = X + h6 a (next unused; out == X: in place). The same operations per
/// element as sparseRowProduct() and the additions, without a call per row: on small matrices the
/// calls cost more than the sums. No array may overlap another (but out X). X is only read: the
/// in-place step writes through out.
struct Rk4StageArgs {
  int stage, n, nz;
  const int *rowBegin, *rowEnd, *cols;
  const double* vals;
  const int *uBegin, *uCols;
  const double* J;
  long ldJ;
  const double* Xs;
  double *dk, *a;
  const double* X;
  double* next;
  double ch, h6;
  double* out = nullptr;  ///< stage 3's result: X itself (in place) or another n x nz matrix
};
void rk4SensitivityStage(const Rk4StageArgs& s);

/// The stage sums alone over n entries (integrator/rk4.hpp), d the stage derivative: stage 0:
/// a = d, next = X + ch d; stages 1, 2: a += 2 d, next = X + ch d; stage 3: a += d, X += h6 a
/// (next unused). No array may overlap another.
void rk4Stage(int stage, long n, const double* d, double* a, double* X, double ch, double h6,
              double* next);

/// The instruction set the kernels run with here: "avx2" or "sse2" (or "scalar"
/// where the build has no multi-versioning).
const char* isa();

}  // namespace tubempc::simd
