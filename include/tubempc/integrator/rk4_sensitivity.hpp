// Fixed-step RK4 with exact forward sensitivities of the discrete integrator (the RK4
// stages themselves are differentiated, so derivatives are consistent with the
// simulation). For x' = F(x, u) with u held constant:
//   X = d x / d(x_start, u),   X_0 = [I 0],   dk_i = F_x(x_i) (X + c_i h dk_{i-1}) + [0 F_u]
// The product F_x Xs is most of the work, and F_x is mostly exact zeros (the tube ODE's 65 x 65
// state block has about 430 nonzeros, the quadrotor's 10 x 10 has 11; docs/performance.md):
// each row of dk is the sum of one row of Xs per nonzero of that row of F_x. The nonzeros come
// either from a fixed pattern (setPattern(), a superset given by the problem: listed once, read
// at every stage without a scan) or from a scan of F_x at every stage. Skipping a zero term
// changes no sum, and the terms are added in column order either way, so both give the dense
// product's result up to the order of additions.
// The stage matrices are row-major, so that every such row is one contiguous axpy; one pass
// per row of dk also forms the row of the next stage's Xs and of the weighted sum.
// All workspace is allocated at construction (and by setPattern()).
#pragma once
#include <cstddef>
#include <vector>

#include "tubempc/core/simd.hpp"
#include "tubempc/core/types.hpp"

namespace tubempc {

class Rk4Sensitivity {
 public:
  using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  Rk4Sensitivity(int nx, int nu)
      : nx_(nx),
        nu_(nu),
        xs_(nx),
        k_(4, VecX(nx)),
        J_(nx, nx + nu),
        dk_(nx, nx + nu),
        acc_(nx, nx + nu),
        Xa_(nx, nx + nu),
        Xb_(nx, nx + nu),
        Xr_(nx, nx + nu),
        rowStart_(static_cast<std::size_t>(nx) + 1),
        rowEnd_(static_cast<std::size_t>(nx)),
        cols_(static_cast<std::size_t>(nx) * nx),
        vals_(static_cast<std::size_t>(nx) * nx),
        at_(static_cast<std::size_t>(nx) * nx),
        uStart_(static_cast<std::size_t>(nx) + 1),
        uCols_(static_cast<std::size_t>(nx) * nu),
        uStartAll_(static_cast<std::size_t>(nx) + 1),
        uColsAll_(static_cast<std::size_t>(nx) * nu) {
    // Without a pattern every entry of F_u is added (the zeros add nothing).
    for (int r = 0; r <= nx; ++r) uStartAll_[r] = r * nu;
    for (int r = 0; r < nx; ++r)
      for (int j = 0; j < nu; ++j) uColsAll_[static_cast<std::size_t>(r) * nu + j] = nx + j;
  }

  /// Fixes where F_x may be nonzero: pattern is nx x (nx + nu) (the state block is read),
  /// != 0 wherever [F_x F_u] may be nonzero at any point. A superset is exact; an entry of
  /// [F_x F_u] outside it would be dropped, so verifyNext() checks one stage against it.
  void setPattern(const MatXX& pattern) {
    const int n = nx_;
    fixed_ = true;
    violated_ = false;
    std::size_t at = 0;
    for (int r = 0; r < n; ++r) {
      rowStart_[r] = static_cast<int>(at);
      for (int c = 0; c < n; ++c)
        if (pattern(r, c) != 0) cols_[at++] = c;
    }
    rowStart_[n] = static_cast<int>(at);
    for (int r = 0; r < n; ++r) {
      rowEnd_[r] = rowStart_[r + 1];
      for (int e = rowStart_[r]; e < rowEnd_[r]; ++e) at_[e] = cols_[e] * J_.outerStride() + r;
    }
    // The entries of F_u, read straight from J at every stage.
    at = 0;
    for (int r = 0; r < n; ++r) {
      uStart_[r] = static_cast<int>(at);
      for (int j = 0; j < nu_; ++j)
        if (pattern(r, n + j) != 0) uCols_[at++] = n + j;
    }
    uStart_[n] = static_cast<int>(at);
  }
  /// Whether a fixed pattern is in use (false before setPattern() or after a violation).
  bool fixedPattern() const { return fixed_; }
  /// The next step's first stage scans [F_x F_u] and, if it has a nonzero outside the pattern,
  /// drops the pattern for good (scanning from then on) and sets patternViolated().
  void verifyNext() { verify_ = fixed_; }
  bool patternViolated() const { return violated_; }

  /// One step: from (x, X) to (x, X) in place. dyn(x, u, xdot, J*) -> bool. X is nx x
  /// (nx + nu); row-major X is used in place, column-major X goes through a row-major copy.
  template <class Dyn, class XMat>
  bool step(const Dyn& dyn, VecX& x, XMat& X, const VecX& u, double h) {
    if constexpr (XMat::IsRowMajor) {
      return stepRowMajor(dyn, x, X.data(), x, X.data(), u, h);
    } else {
      Xr_ = X;
      if (!stepRowMajor(dyn, x, Xr_.data(), x, Xr_.data(), u, h)) return false;
      X = Xr_;
      return true;
    }
  }
  /// One step from (x0, X0) to (x1, X1), row-major, bitwise the in-place step: no copy of X0
  /// (the RTI keeps every node's sensitivity). x1 must not alias x0, nor X1 X0.
  template <class Dyn>
  bool step(const Dyn& dyn, const VecX& x0, const RowMat& X0, VecX& x1, RowMat& X1, const VecX& u,
            double h) {
    return stepRowMajor(dyn, x0, X0.data(), x1, X1.data(), u, h);
  }

  /// One step without sensitivities.
  template <class Dyn>
  bool step(const Dyn& dyn, VecX& x, const VecX& u, double h) {
    static constexpr double c[4] = {0.0, 0.5, 0.5, 1.0};
    for (int i = 0; i < 4; ++i) {
      if (i == 0)
        xs_ = x;
      else
        xs_ = x + (c[i] * h) * k_[i - 1];
      if (!dyn(xs_, u, k_[i], nullptr)) return false;
    }
    x += (h / 6.0) * (k_[0] + 2.0 * k_[1] + 2.0 * k_[2] + k_[3]);
    return true;
  }

 private:
  // From (x, X) to (xOut, XOut), which may be (x, X) itself.
  template <class Dyn>
  bool stepRowMajor(const Dyn& dyn, const VecX& x, const double* X, VecX& xOut, double* XOut,
                    const VecX& u, double h) {
    static constexpr double c[4] = {0.0, 0.5, 0.5, 1.0};
    const int n = nx_, nz = nx_ + nu_;
    const double* Xs = X;  // stage 0: Xs = X
    RowMat* next = &Xa_;
    for (int i = 0; i < 4; ++i) {
      if (i == 0)
        xs_ = x;
      else
        xs_ = x + (c[i] * h) * k_[i - 1];
      if (!dyn(xs_, u, k_[i], &J_)) return false;
      if (verify_) {
        verify_ = false;
        if (!patternHolds()) {
          fixed_ = false;
          violated_ = true;
        }
      }
      if (fixed_)
        gatherValues();
      else
        scanValues();
      // Row by row, dk = F_x Xs + [0 F_u], then acc += w dk and the next stage's Xs = X + c h dk
      // (into the buffer not being read), in one call of the kernel of core/simd.hpp.
      simd::Rk4StageArgs a;
      a.stage = i;
      a.n = n;
      a.nz = nz;
      a.rowBegin = rowStart_.data();
      a.rowEnd = rowEnd_.data();
      a.cols = cols_.data();
      a.vals = vals_.data();
      a.uBegin = fixed_ ? uStart_.data() : uStartAll_.data();
      a.uCols = fixed_ ? uCols_.data() : uColsAll_.data();
      a.J = J_.data();
      a.ldJ = J_.outerStride();
      a.Xs = Xs;
      a.dk = dk_.data();
      a.a = acc_.data();
      a.X = X;
      a.next = next->data();
      a.ch = i < 3 ? c[i + 1] * h : 0.0;
      a.h6 = h / 6.0;
      a.out = XOut;
      simd::rk4SensitivityStage(a);
      if (i < 3) {
        Xs = next->data();
        next = next == &Xa_ ? &Xb_ : &Xa_;
      }
    }
    xOut = x + (h / 6.0) * (k_[0] + 2.0 * k_[1] + 2.0 * k_[2] + k_[3]);  // x's += per entry
    return true;
  }

  // The fixed pattern's values, read from F_x.
  void gatherValues() {
    const double* J = J_.data();
    for (int e = 0, ne = rowStart_[nx_]; e < ne; ++e) vals_[e] = J[at_[e]];
  }
  // The nonzeros of F_x, listed per row in column order (row r from r nx on).
  void scanValues() {
    const int n = nx_;
    for (int r = 0; r < n; ++r) rowStart_[r] = rowEnd_[r] = r * n;
    for (int col = 0; col < n; ++col)
      for (int r = 0; r < n; ++r) {
        const double v = J_(r, col);
        if (v != 0) {
          const std::size_t at = static_cast<std::size_t>(rowEnd_[r]++);
          cols_[at] = col;
          vals_[at] = v;
        }
      }
  }
  // Whether every nonzero of [F_x F_u] is in the fixed pattern (rows listed in column order).
  bool patternHolds() const {
    const int n = nx_;
    for (int r = 0; r < n; ++r) {
      int e = rowStart_[r];
      for (int col = 0; col < n; ++col) {
        const bool listed = e < rowStart_[r + 1] && cols_[e] == col;
        if (listed)
          ++e;
        else if (J_(r, col) != 0)
          return false;
      }
      e = uStart_[r];
      for (int col = n; col < n + nu_; ++col) {
        if (e < uStart_[r + 1] && uCols_[e] == col)
          ++e;
        else if (J_(r, col) != 0)
          return false;
      }
    }
    return true;
  }

  int nx_, nu_;
  bool fixed_ = false, verify_ = false, violated_ = false;
  VecX xs_;
  std::vector<VecX> k_;
  MatXX J_;
  RowMat dk_, acc_, Xa_, Xb_, Xr_;         ///< stage derivative, weighted sum, Xs buffers, X copy
  std::vector<int> rowStart_;              ///< per row of F_x: where its entries start in cols_
  std::vector<int> rowEnd_;                ///< ... and end (the scan's rows start at r nx)
  std::vector<int> cols_;                  ///< the entries' columns ...
  std::vector<double> vals_;               ///< ... and values at this stage
  std::vector<Eigen::Index> at_;           ///< the pattern's entries' offsets in J
  std::vector<int> uStart_, uCols_;        ///< the pattern's entries of F_u (columns of J) per row
  std::vector<int> uStartAll_, uColsAll_;  ///< all entries of F_u (the scan's)
};

}  // namespace tubempc
