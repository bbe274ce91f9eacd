// Packing a symmetric n x n matrix into its n(n+1)/2 upper-triangular entries and back
// (method section 3: Q is a tube state stored by its upper triangle). Order: row by row,
// (0,0), (0,1), ..., (0,n-1), (1,1), (1,2), ..., (n-1,n-1).
#pragma once
#include "tubempc/core/types.hpp"

namespace tubempc {

/// Position of entry (i, j), i <= j, in the packed vector.
constexpr int symIndex(int n, int i, int j) {
  if (i > j) {
    const int t = i;
    i = j;
    j = t;
  }
  return i * n - i * (i - 1) / 2 + (j - i);
}

template <int N, class D>
void packSym(const Eigen::MatrixBase<D>& Q, Eigen::Ref<Vec<symSize(N), typename D::Scalar>> v) {
  int k = 0;
  for (int i = 0; i < N; ++i)
    for (int j = i; j < N; ++j) v(k++) = Q(i, j);
}

template <int N, class T>
Vec<symSize(N), T> packSym(const Mat<N, N, T>& Q) {
  Vec<symSize(N), T> v;
  int k = 0;
  for (int i = 0; i < N; ++i)
    for (int j = i; j < N; ++j) v(k++) = Q(i, j);
  return v;
}

template <int N, class D, class T>
void unpackSym(const Eigen::MatrixBase<D>& v, Mat<N, N, T>& Q) {
  int k = 0;
  for (int i = 0; i < N; ++i)
    for (int j = i; j < N; ++j) {
      Q(i, j) = v(k);
      Q(j, i) = v(k);
      ++k;
    }
}

}  // namespace tubempc
