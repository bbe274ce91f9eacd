// The multi-versioned shape-rate kernel of tube/shape_kernel.hpp. Compiled with
// -ffp-contract=off (CMakeLists.txt), as src/core/simd.cpp: a clone with FMA must not fuse
// a * x + y. No AVX-512 clone (valgrind, which runs the instruction budgets, cannot execute it).
// The clone is chosen by hand at the first call: with target_clones, Clang 14 made no AVX2
// clone of this file's dispatcher.
// Sizes up to kFixed get a body with the size fixed at compile time (the column sums then live
// in registers over a row's entries); larger ones run the same loops with the size at run time.
#include "tubempc/tube/shape_kernel.hpp"

#include <cstring>

#if defined(__x86_64__) && (defined(__clang__) || defined(__GNUC__))
#define TUBEMPC_SHAPE_AVX2 1
#else
#define TUBEMPC_SHAPE_AVX2 0
#endif

namespace tubempc::shape_kernel {

namespace {
constexpr int kFixed = 12;

using V4 = double __attribute__((vector_size(32)));
using V2 = double __attribute__((vector_size(16)));
// Entries s .. s + |V| of vech Phi's row r (see shapeRate()). Vectors only in locals (no
// vector arguments or results: their ABI differs between the clones).
// pt's entries are ptStride apart: 1 reads a stored transpose, NC a row of the column-major P
// (gathered into the vector: cheaper than the scalar stores of the transpose).
template <class V, int ptStride = 1>
__attribute__((always_inline)) inline void combine(const double* p, const double* pt,
                                                   const double* q, const double* b,
                                                   const double* om, double c, double l, double k,
                                                   double* o) {
  constexpr int w = static_cast<int>(sizeof(V) / sizeof(double));
  V cv, lv, kv, e, x;
  for (int i = 0; i < w; ++i) {
    cv[i] = c;
    lv[i] = l;
    kv[i] = k;
  }
  std::memcpy(&e, p, sizeof e);
  if constexpr (ptStride == 1) {
    std::memcpy(&x, pt, sizeof x);
  } else {
    for (int i = 0; i < w; ++i) x[i] = pt[i * ptStride];
  }
  e += x;
  std::memcpy(&x, q, sizeof x);
  e += cv * x;
  std::memcpy(&x, b, sizeof x);
  e += lv * x;
  std::memcpy(&x, om, sizeof x);
  e += kv * x;
  std::memcpy(o, &e, sizeof e);
}

// Row r of A - G K, a row of G: A(r, j) less G(r, l) K(l, j) over r's inputs in order.
__attribute__((always_inline)) inline void gRowValues(const ShapeArgs& a, int n, int r, double* v) {
  for (int j = 0; j < n; ++j) v[j] = a.aclA[j * n + r];
  for (int t = a.gStart[r]; t < a.gStart[r + 1]; ++t) {
    const double g = a.gValue[t];
    const double* k = a.K + a.gInput[t] * n;
    for (int j = 0; j < n; ++j) v[j] -= g * k[j];
  }
}

// NC > 0: n = NC fixed; NC = 0: n at run time (a.n). The operands are read into locals once:
// a store through a double* may alias the ShapeArgs for the compiler (memcpy's always), which
// then reloaded every field at every row.
template <int NC>
__attribute__((always_inline)) inline void shapeImpl(const ShapeArgs& a) {
  const int n = NC > 0 ? NC : a.n;
  const int* const rowStart = a.rowStart;
  const int* const off = a.off;
  const bool* const gRow = a.gRow;
  const double* const aclA = a.aclA;
  const double* const aclG = a.aclG;
  const bool formG = a.K != nullptr;  // G's rows from A and K: all n entries, in order
  const double* const Q = a.Q;
  const double* const Om = a.Om;
  const double* const bwb = a.bwb;
  double* const out = a.out;
  double* const P = a.work;      // P.col(r) = (Acl Q).row(r)^T
  double* const Pt = P + n * n;  // its transpose
  for (int r = 0; r < n; ++r) {
    const double* src = (gRow[r] && !formG ? aclG : aclA) + r;
    const int e0 = rowStart[r], e1 = rowStart[r + 1];
    const bool form = formG && gRow[r];
    if constexpr (NC > 0) {
      double s[NC] = {};
      if (form) {
        double v[NC];
        gRowValues(a, NC, r, v);
        for (int j = 0; j < NC; ++j) {
          const double* x = Q + j * NC;
          for (int t = 0; t < NC; ++t) s[t] += v[j] * x[t];
        }
      } else {
        for (int e = e0; e < e1; ++e) {
          const double v = src[off[e]];
          const double* x = Q + off[e];
          for (int t = 0; t < NC; ++t) s[t] += v * x[t];
        }
      }
      for (int t = 0; t < NC; ++t) P[r * NC + t] = s[t];
    } else {
      double* p = P + r * n;
      double* v = Pt + n * n;  // the scratch's last n entries
      if (form) gRowValues(a, n, r, v);
      for (int t = 0; t < n; ++t) p[t] = 0.0;
      for (int e = e0; e < e1; ++e) {
        const double ve = form ? v[e - e0] : src[off[e]];
        const double* x = Q + off[e];
        for (int t = 0; t < n; ++t) p[t] += ve * x[t];
      }
      for (int t = 0; t < n; ++t) Pt[t * n + r] = p[t];
    }
  }
  // Entry (r, s), s >= r, of row r (stored contiguously: vech runs along the lower columns).
  // P(r, s) from the transpose Pt at a run-time size, gathered from P's row r at a fixed one.
  constexpr int ptStride = NC > 0 ? NC : 1;
  const double c = a.c, l = a.lambda, k = a.kappa;
  // Unrolled at a fixed size: every row's vector blocks are then known at compile time.
#pragma GCC unroll 16
  for (int r = 0, q = 0; r < n; q += n - r, ++r) {
    const double *p = P + r * n, *qc = Q + r * n, *om = Om + r * n;
    const double* pt = NC > 0 ? P + r : Pt + r * n;  // P(r, s) = pt[s * ptStride]
    const double* b = bwb + q - r;
    double* o = out + q - r;
    int s = r;
    for (; s + 4 <= n; s += 4)
      combine<V4, ptStride>(p + s, pt + s * ptStride, qc + s, b + s, om + s, c, l, k, o + s);
    if (s + 2 <= n) {
      combine<V2, ptStride>(p + s, pt + s * ptStride, qc + s, b + s, om + s, c, l, k, o + s);
      s += 2;
    }
    if (s < n) {
      double e = p[s] + pt[s * ptStride];
      e += c * qc[s];
      e += l * b[s];
      e += k * om[s];
      o[s] = e;
    }
  }
}

template <int N>
__attribute__((always_inline)) inline bool dispatch(const ShapeArgs& a) {
  if constexpr (N > kFixed) {
    return false;
  } else {
    if (a.n == N) {
      shapeImpl<N>(a);
      return true;
    }
    return dispatch<N + 1>(a);
  }
}

void shapeDefault(const ShapeArgs& a) {
  if (!dispatch<1>(a)) shapeImpl<0>(a);
}

#if TUBEMPC_SHAPE_AVX2
__attribute__((target("avx2"))) void shapeAvx2(const ShapeArgs& a) {
  if (!dispatch<1>(a)) shapeImpl<0>(a);
}
#endif

using Kernel = void (*)(const ShapeArgs&);
Kernel pick() {
#if TUBEMPC_SHAPE_AVX2
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx2")) return shapeAvx2;
#endif
  return shapeDefault;
}
}  // namespace

void shapeRate(const ShapeArgs& a) {
  static const Kernel kernel = pick();
  kernel(a);
}

}  // namespace tubempc::shape_kernel
