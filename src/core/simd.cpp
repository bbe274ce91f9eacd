// The multi-versioned kernels of core/simd.hpp. This file is compiled with -ffp-contract=off
// (CMakeLists.txt): a clone with FMA must not fuse a * x + y, or its rounding would differ from
// the SSE2 clone's. No AVX-512 clone: valgrind, under which the instruction budgets run
// (tests/perf), cannot execute it, and the loader's choice follows the host's CPUID there too.
#include "tubempc/core/simd.hpp"

#include <utility>

#if defined(__x86_64__) && defined(__ELF__) && (defined(__clang__) || defined(__GNUC__))
#define TUBEMPC_CLONES __attribute__((target_clones("avx2", "default")))
#define TUBEMPC_HAVE_CLONES 1
#else
#define TUBEMPC_CLONES
#define TUBEMPC_HAVE_CLONES 0
#endif

namespace tubempc::simd {

namespace {
// Columns j..j+B of the sparse row product, the B sums held in registers over all entries.
// Always inlined: a call would run the default (SSE2) code from inside the AVX2 clone.
template <int B>
__attribute__((always_inline)) inline int sparseRowBlocks(int n, int ne, const double* vals,
                                                          const int* cols, const double* X, int ld,
                                                          double* d, int j) {
  for (; j + B <= n; j += B) {
    double s[B] = {};
    for (int e = 0; e < ne; ++e) {
      const double v = vals[e];
      const double* x = X + static_cast<long>(cols[e]) * ld + j;
      for (int t = 0; t < B; ++t) s[t] += v * x[t];
    }
    for (int t = 0; t < B; ++t) d[j + t] = s[t];
  }
  return j;
}

// All n columns in blocks of 32, 8, 4, 2 and 1.
__attribute__((always_inline)) inline void blockedRowProduct(int n, int ne, const double* vals,
                                                             const int* cols, const double* X,
                                                             int ld, double* d) {
  int j = sparseRowBlocks<32>(n, ne, vals, cols, X, ld, d, 0);
  j = sparseRowBlocks<8>(n, ne, vals, cols, X, ld, d, j);
  j = sparseRowBlocks<4>(n, ne, vals, cols, X, ld, d, j);
  j = sparseRowBlocks<2>(n, ne, vals, cols, X, ld, d, j);
  sparseRowBlocks<1>(n, ne, vals, cols, X, ld, d, j);
}
}  // namespace

TUBEMPC_CLONES void sparseRowProduct(int n, int ne, const double* vals, const int* cols,
                                     const double* X, int ld, double* d) {
  blockedRowProduct(n, ne, vals, cols, X, ld, d);
}

namespace {
// The stage loops of rk4SensitivityStage(), with restrict parameters so that they vectorise
// without run-time overlap checks, one vector per iteration (rows are short: the compiler's
// four-fold unroll would leave a row of 14 to the remainder loop).
#define TUBEMPC_INLINE __attribute__((always_inline)) inline
#ifdef __clang__
#define TUBEMPC_SHORT_LOOP _Pragma("clang loop interleave_count(1)")
#else
#define TUBEMPC_SHORT_LOOP
#endif
TUBEMPC_INLINE void stageFirst(long n, const double* __restrict d, double* __restrict a,
                               const double* __restrict X, double ch, double* __restrict next) {
  TUBEMPC_SHORT_LOOP
  for (long i = 0; i < n; ++i) {
    a[i] = d[i];
    next[i] = X[i] + ch * d[i];
  }
}
TUBEMPC_INLINE void stageMiddle(long n, const double* __restrict d, double* __restrict a,
                                const double* __restrict X, double ch, double* __restrict next) {
  TUBEMPC_SHORT_LOOP
  for (long i = 0; i < n; ++i) {
    a[i] += 2.0 * d[i];
    next[i] = X[i] + ch * d[i];
  }
}
TUBEMPC_INLINE void stageLast(long n, const double* __restrict d, double* __restrict a,
                              double* __restrict X, double h6) {
  TUBEMPC_SHORT_LOOP
  for (long i = 0; i < n; ++i) {
    a[i] += d[i];
    X[i] += h6 * a[i];
  }
}
// stageLast() into another matrix: the step from X to out (no copy of X before the step).
TUBEMPC_INLINE void stageLastTo(long n, const double* __restrict d, double* __restrict a,
                                const double* __restrict X, double h6, double* __restrict out) {
  TUBEMPC_SHORT_LOOP
  for (long i = 0; i < n; ++i) {
    a[i] += d[i];
    out[i] = X[i] + h6 * a[i];
  }
}
TUBEMPC_INLINE void stageSums(int stage, long n, const double* d, double* a, const double* X,
                              double ch, double h6, double* next, double* out) {
  if (stage == 0)
    stageFirst(n, d, a, X, ch, next);
  else if (stage < 3)
    stageMiddle(n, d, a, X, ch, next);
  else if (out == X)
    stageLast(n, d, a, out, h6);  // in place: out is X, writable
  else
    stageLastTo(n, d, a, X, h6, out);
}

// One row of dk for rows of a compile-time length NZ: the entries' sums as sparseRowProduct()
// forms them (from zero, in entry order), held in registers, then F_u's entries.
template <int NZ>
TUBEMPC_INLINE void fixedRow(int ne, const double* __restrict vals, const int* __restrict cols,
                             const double* __restrict Xs, int u0, int u1, const int* uCols,
                             const double* __restrict J, long ldJ, int r, double* __restrict d) {
  double t[NZ];
  for (int j = 0; j < NZ; ++j) t[j] = 0.0;
  for (int e = 0; e < ne; ++e) {
    const double v = vals[e];
    const double* x = Xs + static_cast<long>(cols[e]) * NZ;
    for (int j = 0; j < NZ; ++j) t[j] += v * x[j];
  }
  for (int j = 0; j < NZ; ++j) d[j] = t[j];
  for (int e = u0; e < u1; ++e) {
    const int c = uCols[e];
    d[c] += J[c * ldJ + r];
  }
}
// The stage for rows of compile-time length NZ: no loop remainders, no per-row set-up of the
// run-time kernel (most of its cost on the rows of 3 to 16 entries of the small models).
template <int NZ>
TUBEMPC_INLINE void fixedStage(const Rk4StageArgs& s) {
  const int n = s.n;
  const int *rowBegin = s.rowBegin, *rowEnd = s.rowEnd, *cols = s.cols, *uBegin = s.uBegin,
            *uCols = s.uCols;
  const double *vals = s.vals, *Xs = s.Xs, *J = s.J;
  const long ldJ = s.ldJ;
  double* dk = s.dk;
  for (int r = 0; r < n; ++r) {
    const int e0 = rowBegin[r];
    fixedRow<NZ>(rowEnd[r] - e0, vals + e0, cols + e0, Xs, uBegin[r], uBegin[r + 1], uCols, J, ldJ,
                 r, dk + static_cast<long>(r) * NZ);
  }
  stageSums(s.stage, static_cast<long>(n) * NZ, dk, s.a, s.X, s.ch, s.h6, s.next, s.out);
}
// fixedStage<nz>() if nz is one of Z + 1 (true), else false.
template <int... Z>
TUBEMPC_INLINE bool fixedStageFor(int nz, const Rk4StageArgs& s, std::integer_sequence<int, Z...>) {
  return ((nz == Z + 1 ? (fixedStage<Z + 1>(s), true) : false) || ...);
}
constexpr int kFixedRowsMax = 16;  // row lengths (nx + nu) with a compile-time kernel
#undef TUBEMPC_INLINE
#undef TUBEMPC_SHORT_LOOP
}  // namespace

TUBEMPC_CLONES void rk4SensitivityStage(const Rk4StageArgs& s) {
  const int nz = s.nz, stage = s.stage;
  if (nz <= kFixedRowsMax && fixedStageFor(nz, s, std::make_integer_sequence<int, kFixedRowsMax>{}))
    return;
  const double *Xs = s.Xs, *J = s.J;
  const long ldJ = s.ldJ;
  // The stage sums: over the whole matrices at once for short rows (a loop per row would be
  // mostly its remainder), row by row while the row of dk is fresh otherwise (fewer
  // instructions on the tube RTI's long rows).
  const bool shortRows = nz < 32;
  for (int r = 0; r < s.n; ++r) {
    const long o = static_cast<long>(r) * nz;
    double* d = s.dk + o;
    const int e0 = s.rowBegin[r], ne = s.rowEnd[r] - e0;
    const double* vals = s.vals + e0;
    const int* cols = s.cols + e0;
    // The row product as sparseRowProduct(): sums from zero in entry order (rows of one or
    // two entries, most rows of small models' F_x, in one plain loop each).
    if (ne == 1)
      detail::sparseRow1(nz, vals[0], Xs + static_cast<long>(cols[0]) * nz, d);
    else if (ne == 2)
      detail::sparseRow2(nz, vals[0], Xs + static_cast<long>(cols[0]) * nz, vals[1],
                         Xs + static_cast<long>(cols[1]) * nz, d);
    else
      blockedRowProduct(nz, ne, vals, cols, Xs, nz, d);
    for (int e = s.uBegin[r]; e < s.uBegin[r + 1]; ++e) {
      const int c = s.uCols[e];
      d[c] += J[c * ldJ + r];
    }
    if (!shortRows)
      stageSums(stage, nz, d, s.a + o, s.X + o, s.ch, s.h6, s.next + o,
                stage == 3 ? s.out + o : nullptr);
  }
  if (shortRows)
    stageSums(stage, static_cast<long>(s.n) * nz, s.dk, s.a, s.X, s.ch, s.h6, s.next, s.out);
}

TUBEMPC_CLONES void rk4Stage(int stage, long n, const double* d, double* a, double* X, double ch,
                             double h6, double* next) {
  stageSums(stage, n, d, a, X, ch, h6, next, X);
}

const char* isa() {
#if TUBEMPC_HAVE_CLONES
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx2")) return "avx2";
  return "sse2";
#else
  return "scalar";
#endif
}

}  // namespace tubempc::simd
