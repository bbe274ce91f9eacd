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

/// The instruction set the kernels run with here: "avx2" or "sse2" (or "scalar"
/// where the build has no multi-versioning).
const char* isa();

}  // namespace tubempc::simd
