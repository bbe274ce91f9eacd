// Fixed-step RK4 with exact forward sensitivities of the discrete integrator (the RK4
// stages themselves are differentiated, so derivatives are consistent with the
// simulation). For x' = F(x, u) with u held constant:
//   X = d x / d(x_start, u),   X_0 = [I 0],   dk_i = F_x(x_i) (X + c_i h dk_{i-1}) + [0 F_u]
// The product F_x Xs is most of the work, and F_x is mostly exact zeros (the tube ODE's 65 x 65
// state block has about 430 nonzeros, the quadrotor's 10 x 10 has 11; docs/performance.md):
// each stage lists the nonzeros of F_x and adds one row of Xs per nonzero. Skipping a zero
// term changes no sum, so the result is the dense product's up to the order of additions.
// The stage matrices are row-major, so that every such row is one contiguous axpy.
// All workspace is allocated at construction.
#pragma once
#include <vector>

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
        J_(4, MatXX(nx, nx + nu)),
        dk_(nx, nx + nu),
        acc_(nx, nx + nu),
        Xs_(nx, nx + nu),
        rowCount_(static_cast<std::size_t>(nx)),
        cols_(static_cast<std::size_t>(nx) * nx),
        vals_(static_cast<std::size_t>(nx) * nx) {}

  /// One step: from (x, X) to (x, X) in place. dyn(x, u, xdot, J*) -> bool.
  template <class Dyn>
  bool step(const Dyn& dyn, VecX& x, MatXX& X, const VecX& u, double h) {
    static constexpr double c[4] = {0.0, 0.5, 0.5, 1.0};
    static constexpr double w[4] = {1.0, 2.0, 2.0, 1.0};
    acc_.setZero();
    for (int i = 0; i < 4; ++i) {
      if (i == 0) {
        xs_ = x;
        Xs_ = X;
      } else {
        xs_ = x + (c[i] * h) * k_[i - 1];
        Xs_ = X + (c[i] * h) * dk_;
      }
      if (!dyn(xs_, u, k_[i], &J_[i])) return false;
      // dk = F_x Xs + [0 F_u]
      sparseProduct(J_[i]);
      dk_.rightCols(nu_) += J_[i].rightCols(nu_);
      acc_ += w[i] * dk_;
    }
    x += (h / 6.0) * (k_[0] + 2.0 * k_[1] + 2.0 * k_[2] + k_[3]);
    X += (h / 6.0) * acc_;
    return true;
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
  // dk_ = J.leftCols(nx) Xs_ over the nonzeros of J's state block, listed per row.
  void sparseProduct(const MatXX& J) {
    const int n = nx_;
    std::fill(rowCount_.begin(), rowCount_.end(), 0);
    for (int col = 0; col < n; ++col)
      for (int r = 0; r < n; ++r) {
        const double v = J(r, col);
        if (v != 0) {
          const std::size_t at = static_cast<std::size_t>(r) * n + rowCount_[r]++;
          cols_[at] = col;
          vals_[at] = v;
        }
      }
    for (int r = 0; r < n; ++r) {
      auto row = dk_.row(r);
      row.setZero();
      const std::size_t base = static_cast<std::size_t>(r) * n;
      for (int e = 0; e < rowCount_[r]; ++e) row += vals_[base + e] * Xs_.row(cols_[base + e]);
    }
  }

  int nx_, nu_;
  VecX xs_;
  std::vector<VecX> k_;
  std::vector<MatXX> J_;
  RowMat dk_, acc_, Xs_;
  std::vector<int> rowCount_, cols_;  ///< per row of F_x: its nonzeros' columns ...
  std::vector<double> vals_;          ///< ... and values (row r at r nx)
};

}  // namespace tubempc
