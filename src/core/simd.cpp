// The multi-versioned kernels of core/simd.hpp. This file is compiled with -ffp-contract=off
// (CMakeLists.txt): a clone with FMA must not fuse a * x + y, or its rounding would differ from
// the SSE2 clone's. No AVX-512 clone: valgrind, under which the instruction budgets run
// (tests/perf), cannot execute it, and the loader's choice follows the host's CPUID there too.
#include "tubempc/core/simd.hpp"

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
template <int B>
inline int sparseRowBlocks(int n, int ne, const double* vals, const int* cols, const double* X,
                           int ld, double* d, int j) {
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
}  // namespace

TUBEMPC_CLONES void sparseRowProduct(int n, int ne, const double* vals, const int* cols,
                                     const double* X, int ld, double* d) {
  int j = sparseRowBlocks<32>(n, ne, vals, cols, X, ld, d, 0);
  j = sparseRowBlocks<8>(n, ne, vals, cols, X, ld, d, j);
  j = sparseRowBlocks<4>(n, ne, vals, cols, X, ld, d, j);
  j = sparseRowBlocks<2>(n, ne, vals, cols, X, ld, d, j);
  sparseRowBlocks<1>(n, ne, vals, cols, X, ld, d, j);
}

TUBEMPC_CLONES void rk4Stage(int stage, long n, const double* __restrict d, double* __restrict a,
                             double* __restrict X, double ch, double h6, double* __restrict next) {
  if (stage == 0) {
    for (long i = 0; i < n; ++i) {
      a[i] = d[i];
      next[i] = X[i] + ch * d[i];
    }
  } else if (stage < 3) {
    for (long i = 0; i < n; ++i) {
      a[i] += 2.0 * d[i];
      next[i] = X[i] + ch * d[i];
    }
  } else {
    for (long i = 0; i < n; ++i) {
      a[i] += d[i];
      X[i] += h6 * a[i];
    }
  }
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
