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

/// sparseRowProduct() with rows of one or two entries summed inline (a call into the
/// multi-versioned kernel costs more than such a row on the small matrices of certainty-
/// equivalent MPC), bitwise the same sums: from zero, in entry order, not fused.
inline void sparseRowProductFew(int n, int ne, const double* vals, const int* cols, const double* X,
                                int ld, double* d) {
#ifdef __clang__
#pragma clang fp contract(off)
#endif
  if (ne > 2) {
    sparseRowProduct(n, ne, vals, cols, X, ld, d);
  } else if (ne == 2) {
    const double v0 = vals[0], v1 = vals[1];
    const double* x0 = X + static_cast<long>(cols[0]) * ld;
    const double* x1 = X + static_cast<long>(cols[1]) * ld;
    for (int j = 0; j < n; ++j) {
      double s = 0.0;
      s += v0 * x0[j];
      s += v1 * x1[j];
      d[j] = s;
    }
  } else if (ne == 1) {
    const double v0 = vals[0];
    const double* x0 = X + static_cast<long>(cols[0]) * ld;
    for (int j = 0; j < n; ++j) {
      double s = 0.0;
      s += v0 * x0[j];
      d[j] = s;
    }
  } else {
    for (int j = 0; j < n; ++j) d[j] = 0.0;
  }
}

/// One stage of the RK4 sensitivities' sums over n entries (integrator/rk4_sensitivity.hpp), d
/// the stage derivative: stage 0: a = d, next = X + ch d; stages 1, 2: a += 2 d, next = X + ch d;
/// stage 3: a += d, X += h6 a (next unused). No array may overlap another.
void rk4Stage(int stage, long n, const double* d, double* a, double* X, double ch, double h6,
              double* next);

/// One RK4 stage of the sensitivities (integrator/rk4_sensitivity.hpp) in one call: for each of
/// the n rows, dk's row = the sparse row product of F_x's entries rowBegin[r]..rowEnd[r] (cols,
/// vals) with the rows of Xs (n x nz, row-major), plus F_u's entries uBegin[r]..uBegin[r + 1]
/// (columns uCols of the column-major J, leading dimension ldJ), then that row's rk4Stage()
/// update. The same operations per element as sparseRowProduct(), the additions and rk4Stage()
/// (bitwise), without a call per row: on small matrices the calls cost more than the sums.
struct Rk4StageArgs {
  int stage, n, nz;
  const int *rowBegin, *rowEnd, *cols;
  const double* vals;
  const int *uBegin, *uCols;
  const double* J;
  long ldJ;
  const double* Xs;
  double *dk, *a, *X, *next;
  double ch, h6;
};
void rk4SensitivityStage(const Rk4StageArgs& s);

/// The instruction set the kernels run with here: "avx2" or "sse2" (or "scalar"
/// where the build has no multi-versioning).
const char* isa();

}  // namespace tubempc::simd
