// A structured linearisation: A = df/dx, B = df/dw (method section 1) at the cost of the
// nonlinear directions only. Most entries of [A B] are constants of the model (the quadrotor:
// every entry but the two columns of tan(x7), tan(x8)), so the full dual of linearize(), one
// derivative direction per state and disturbance, mostly recomputes numbers known in advance.
//
// At construction f is traced once with the structural tracer (model/pair_trace.hpp): entry
// (i, j) of [A B] is constant iff no second derivative d^2 f_i / dz_j dz_l may be nonzero, and
// direction j is nonlinear iff some entry of column j is not constant. The constants are
// stored from one full dual at a point where [A B] is finite. At run time only the nonlinear
// directions are seeded, a few per evaluation of f (fixed-size groups of 4, 2, 1), and their
// columns are written whole over the stored constants.
//
// Why the result is linearize()'s: a dual's value part and each derivative direction are
// computed by their own arithmetic (model/dual.hpp), independent of which other directions are
// seeded, so the values and the nonlinear columns are bitwise the full dual's. A constant entry
// is the same number at every point where f is finite; entries that are zero may differ in the
// sign of the zero only (the full dual forms them as 0 * value), and a non-finite point leaves
// the constants finite where the full dual has 0 * inf = NaN in them.
//
// Fallback: a model whose f does not accept the tracer (detected by a requires-expression: an f
// constrained to other scalar types), no finite construction point, or a model with every
// direction nonlinear uses linearize() itself. Fixed size, no allocation at run time.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>

#include "tubempc/model/derivatives.hpp"
#include "tubempc/model/pair_trace.hpp"

namespace tubempc {

/// f accepts the structural tracer over z = (x, w). Only f's signature is checked: a generic f
/// that branches on its scalar is not detected (it fails to compile, as with the automatic
/// bounder); constrain its scalar type to opt out.
template <class M, class P = trace_detail::PairTrace<M::nx + M::nw>>
concept PairTraceable = requires(const M& m, const Vec<M::nx, P>& x, const Vec<M::nw, P>& w,
                                 Vec<M::nx, P>& out) {
  m.template f<P>(x, w, out);
};

template <InputAffineModel M>
class StructuredLinearization {
 public:
  static constexpr int nx = M::nx, nw = M::nw, nz = nx + nw;

  /// Traces m's f. Use the result with m or a copy of it (same parameters).
  explicit StructuredLinearization(const M& m) {
    if constexpr (PairTraceable<M>) build(m);
  }

  /// As linearize(m, x, w, A, B, fx) (see the file comment for the equality).
  void operator()(const M& m, const Vec<nx>& x, const Vec<nw>& w, Mat<nx, nx>& A, Mat<nx, nw>& B,
                  Vec<nx>* fx = nullptr) const {
    if (!structured_ || nDirs_ == nz) return linearize(m, x, w, A, B, fx);
    // Plain copies: Eigen's unrolled fixed-size assignment was an out-of-line call here.
    std::copy_n(A0_.data(), nx * nx, A.data());
    std::copy_n(B0_.data(), nx * nw, B.data());
    evalDirs(m, x, w, nDirs_, A, &B, fx);
  }

  /// As jacobianX(m, x, w, A, fx): the state directions only. A: Mat<nx, nx> or a Map of one.
  template <class AMat>
  void stateJacobian(const M& m, const Vec<nx>& x, const Vec<nw>& w, AMat& A, Vec<nx>& fx) const {
    if (!structured_ || nDirsX_ == nx) {
      Mat<nx, nx> Ax;
      jacobianX(m, x, w, Ax, fx);
      A = Ax;
      return;
    }
    std::copy_n(A0_.data(), nx * nx, A.data());
    evalDirs(m, x, w, nDirsX_, A, nullptr, &fx);
  }

  /// False where every call falls back to the full dual of linearize().
  bool structured() const { return structured_; }
  /// Nonlinear directions of [A B] (0..nz), of A alone (0..nx).
  int nonlinearDirections() const { return nDirs_; }
  int nonlinearStateDirections() const { return nDirsX_; }
  /// Direction k of the nonlinear ones (ascending: states, then disturbances).
  int direction(int k) const { return dirs_[k]; }
  /// The stored [A B] (constant entries; the nonlinear columns hold the construction point's).
  const Mat<nx, nx>& constantA() const { return A0_; }
  /// 1 where [A B](i, j) may be nonzero at some point (the traced dependence of f_i on x_j,
  /// w_(j-nx)), 0 where it is zero everywhere; all ones when the model could not be traced.
  const Mat<nx, nz>& pattern() const { return pattern_; }
  /// The state columns of pattern(): where A may be nonzero.
  Mat<nx, nx> statePattern() const { return pattern_.template leftCols<nx>(); }
  const Mat<nx, nw>& constantB() const { return B0_; }

 private:
  void build(const M& m) {
    using P = trace_detail::PairTrace<nz>;
    const Vec<nw> qw = m.system().W.q;
    // A point where the full dual is finite (quadtank's sqrt has an infinite derivative at 0,
    // which turns its constant entries into 0 * inf there).
    bool found = false;
    for (const double c : {1.0, 0.5, 0.1, 0.0, 2.0, -0.5, -1.0}) {
      const Vec<nx> x0 = Vec<nx>::Constant(c);
      Vec<nx> f0;
      linearize(m, x0, qw, A0_, B0_, &f0);
      if (A0_.allFinite() && B0_.allFinite() && f0.allFinite()) {
        found = true;
        break;
      }
    }
    if (!found) return;
    Vec<nx, P> xt, out;
    Vec<nw, P> wt;
    for (int i = 0; i < nx; ++i) xt(i) = P::variable(0.0, i);
    for (int i = 0; i < nw; ++i) wt(i) = P::variable(0.0, nx + i);
    m.template f<P>(xt, wt, out);
    for (int i = 0; i < nx; ++i)
      for (int j = 0; j < nz; ++j) pattern_(i, j) = out(i).d.test(j) ? 1.0 : 0.0;
    for (int j = 0; j < nz; ++j) {
      bool nonlinear = false;
      for (int i = 0; i < nx && !nonlinear; ++i)
        for (int l = 0; l < nz && !nonlinear; ++l) nonlinear = out(i).pair(j, l);
      if (nonlinear) {
        dirs_[nDirs_++] = j;
        if (j < nx) ++nDirsX_;
      }
    }
    structured_ = true;
  }

  // Seed dirs_[0..n) in groups of 4, 2, 1 and write their columns; fx from the first
  // evaluation (the value part is the same in every group), by a derivative-free dual if n = 0.
  template <class AMat>
  void evalDirs(const M& m, const Vec<nx>& x, const Vec<nw>& w, int n, AMat& A, Mat<nx, nw>* B,
                Vec<nx>* fx) const {
    int k = 0;
    for (; n - k >= 4; k += 4) group<4>(m, x, w, k, A, B, k == 0 ? fx : nullptr);
    if (n - k >= 2) {
      group<2>(m, x, w, k, A, B, k == 0 ? fx : nullptr);
      k += 2;
    }
    if (n - k >= 1) group<1>(m, x, w, k, A, B, k == 0 ? fx : nullptr);
    if (n == 0 && fx) group<0>(m, x, w, 0, A, B, fx);
  }

  template <int G, class AMat>
  void group(const M& m, const Vec<nx>& x, const Vec<nw>& w, int k0, AMat& A, Mat<nx, nw>* B,
             Vec<nx>* fx) const {
    using D = Dual<double, G>;
    Vec<nx, D> xd, out;
    Vec<nw, D> wd;
    for (int i = 0; i < nx; ++i) xd(i) = D(x(i));
    for (int i = 0; i < nw; ++i) wd(i) = D(w(i));
    for (int g = 0; g < G; ++g) {
      const int j = dirs_[k0 + g];
      (j < nx ? xd(j) : wd(j - nx)).d[g] = 1.0;
    }
    m.template f<D>(xd, wd, out);
    for (int g = 0; g < G; ++g) {
      const int j = dirs_[k0 + g];
      if (j < nx)
        for (int i = 0; i < nx; ++i) A(i, j) = out(i).d[g];
      else
        for (int i = 0; i < nx; ++i) (*B)(i, j - nx) = out(i).d[g];
    }
    if (fx)
      for (int i = 0; i < nx; ++i) (*fx)(i) = out(i).v;
  }

  bool structured_ = false;
  int nDirs_ = 0, nDirsX_ = 0;
  std::array<int, nz> dirs_{};
  Mat<nx, nx> A0_ = Mat<nx, nx>::Zero();
  Mat<nx, nw> B0_ = Mat<nx, nw>::Zero();
  Mat<nx, nz> pattern_ = Mat<nx, nz>::Ones();
};

/// nominalDynamics() (model/derivatives.hpp) with A from a structured linearisation of m.
template <InputAffineModel M>
bool nominalDynamics(const StructuredLinearization<M>& lin, const M& m, const VecX& x,
                     const VecX& u, VecX& xdot, MatXX* J) {
  return nominalDynamicsWith(m, x, u, xdot, J, [&](const Vec<M::nx>& xx, auto& A, Vec<M::nx>& fx) {
    lin.stateJacobian(m, xx, m.system().W.q, A, fx);
  });
}

/// The pattern of [A G 0] (nx x cols, cols >= nx + nu) that nominalDynamics() fills: the
/// traced A, the nonzeros of G, zero columns for the rest (an OCP's slacks). It is an OCP's
/// dynamicsSparsity() (ocp/ocp.hpp): the integrator lists F_x's nonzeros once.
template <InputAffineModel M>
MatXX nominalDynamicsSparsity(const StructuredLinearization<M>& lin, const M& m, int cols) {
  constexpr int nx = M::nx, nu = M::nu;
  MatXX pattern = MatXX::Zero(nx, cols);
  if constexpr (StateInputGain<M>) {
    // A_u and G(x) depend on the state: dense (a superset, as the pattern may be).
    (void)lin;
    pattern.leftCols(nx + nu).setOnes();
    return pattern;
  }
  pattern.leftCols(nx) = lin.statePattern();
  pattern.middleCols(nx, nu) = (m.system().G.array() != 0.0).template cast<double>();
  return pattern;
}

}  // namespace tubempc
