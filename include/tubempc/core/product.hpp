// Matrix products into existing storage that pick the kernel by size: Eigen's blocked GEMM
// pays a fixed overhead that dominates for the small dynamic blocks of certainty-equivalent
// MPC (10 x 13), where the coefficient-based lazy product is several times faster; the
// 65 x 100 blocks of tube MPC keep GEMM. No allocation either way (tests/rti counts malloc).
#pragma once
#include <Eigen/Core>

namespace tubempc {

inline constexpr Eigen::Index kLazyProductFlops = 4096;  ///< m n k below this: lazy product

/// dst = A B (dst must not alias A or B).
template <class D, class A, class B>
void assignProduct(D&& dst, const A& a, const B& b) {
  if (a.rows() * a.cols() * b.cols() < kLazyProductFlops)
    dst.noalias() = a.lazyProduct(b);
  else
    dst.noalias() = a * b;
}

/// dst += w A B (dst must not alias A or B). Pass the scale here, not as w * A: the lazy
/// product would copy a scaled dynamic operand into a heap temporary (Eigen evaluates an
/// operand whose coefficients cost more than a read), GEMM takes it as its alpha.
template <class D, class A, class B>
void addProduct(D&& dst, const A& a, const B& b, double w = 1.0) {
  if (a.rows() * a.cols() * b.cols() < kLazyProductFlops)
    dst.noalias() += w * a.lazyProduct(b);
  else
    dst.noalias() += w * (a * b);
}

}  // namespace tubempc
