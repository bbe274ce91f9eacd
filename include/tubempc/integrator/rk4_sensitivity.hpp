// Fixed-step RK4 with exact forward sensitivities of the discrete integrator (the RK4
// stages themselves are differentiated, so derivatives are consistent with the
// simulation). For x' = F(x, u) with u held constant:
//   X = d x / d(x_start, u),   X_0 = [I 0],   dk_i = F_x(x_i) (X + c_i h dk_{i-1}) + [0 F_u]
// All workspace is allocated at construction.
#pragma once
#include <vector>

#include "tubempc/core/product.hpp"
#include "tubempc/core/types.hpp"

namespace tubempc {

class Rk4Sensitivity {
 public:
  Rk4Sensitivity(int nx, int nu)
      : nx_(nx),
        nu_(nu),
        xs_(nx),
        k_(4, VecX(nx)),
        J_(4, MatXX(nx, nx + nu)),
        dk_(nx, nx + nu),
        acc_(nx, nx + nu),
        Xs_(nx, nx + nu) {}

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
      assignProduct(dk_, J_[i].leftCols(nx_), Xs_);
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
  int nx_, nu_;
  VecX xs_;
  std::vector<VecX> k_;
  std::vector<MatXX> J_;
  MatXX dk_, acc_, Xs_;
};

}  // namespace tubempc
