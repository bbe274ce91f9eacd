// The multi-versioned kernels of core/simd.hpp. This file is compiled with -ffp-contract=off
// (CMakeLists.txt): a clone with FMA must not fuse a * x + y, or its rounding would differ from
// the SSE2 clone's.
#include "tubempc/core/simd.hpp"

#if defined(__x86_64__) && defined(__ELF__) && (defined(__clang__) || defined(__GNUC__))
#define TUBEMPC_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#define TUBEMPC_HAVE_CLONES 1
#else
#define TUBEMPC_CLONES
#define TUBEMPC_HAVE_CLONES 0
#endif

namespace tubempc::simd {

TUBEMPC_CLONES void axpy(int n, double a, const double* __restrict x, double* __restrict y) {
  for (int i = 0; i < n; ++i) y[i] += a * x[i];
}

TUBEMPC_CLONES void addScaled(int n, const double* x, double a, const double* z, double* y) {
  for (int i = 0; i < n; ++i) y[i] = x[i] + a * z[i];
}

const char* isa() {
#if TUBEMPC_HAVE_CLONES
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f")) return "avx512f";
  if (__builtin_cpu_supports("avx2")) return "avx2";
  return "sse2";
#else
  return "scalar";
#endif
}

}  // namespace tubempc::simd
