// A small model of the tests' own, for the layers that take any model (OCPs, the RTI): a cart
// on a spring with cubic drag, pushed towards a wall.
//   state x: x1 = position, x2 = velocity;  input u: u1 = acceleration, |u1| <= 1
//   disturbance w: w1 = an acceleration, |w1| <= 0.1;  constraint x1 <= wall (1 by default)
//   x1' = x2,  x2' = -0.5 x1 - 0.2 x2 - 0.3 x2^3 + w1 + u1
// Its equilibrium at x1 = p needs u1 = 0.5 p. cartCeSettings is the tests' problem on it.
#pragma once
#include "tubempc/model/system.hpp"
#include "tubempc/ocp/ce_ocp.hpp"

namespace tubempc::testing {

class Cart {
 public:
  static constexpr int nx = 2, nu = 1, nw = 1;
  static constexpr const char* kName = "cart";
  static constexpr double kWall = 1.0;

  explicit Cart(double wall = kWall) {
    sys_.G(1, 0) = 1.0;
    sys_.U.lo = Vec<nu>::Constant(-1.0);
    sys_.U.hi = Vec<nu>::Constant(1.0);
    sys_.X.C = MatX<nx>::Zero(nx, 1);
    sys_.X.C(0, 0) = 1.0;
    sys_.X.c = VecX::Constant(1, wall);
    sys_.W.q.setZero();
    sys_.W.Q = Mat<nw, nw>::Constant(0.01);
    validate(sys_, kName);
  }

  template <class T>
  void f(const Vec<nx, T>& x, const Vec<nw, T>& w, Vec<nx, T>& out) const {
    out(0) = x(1);
    out(1) = -0.5 * x(0) - 0.2 * x(1) - 0.3 * x(1) * x(1) * x(1) + w(0);
  }

  const SystemData<nx, nu, nw>& system() const { return sys_; }

  /// The input that holds the cart at position p.
  static Vec<nu> holdingInput(double p) { return Vec<nu>::Constant(0.5 * p); }

 private:
  SystemData<nx, nu, nw> sys_;
};

static_assert(InputAffineModel<Cart>);

/// Certainty-equivalent MPC of the cart to x1 = target at rest, 2 s ahead (10 intervals of 2
/// RK4 steps), unit state weight, input weight 1e-2, L1 weight `softWeight` (0: hard).
inline CeOcpSettings cartCeSettings(double target = 0.9, double softWeight = 0) {
  CeOcpSettings s;
  s.N = 10;
  s.steps = 2;
  s.dt = 0.2;
  s.xref = (VecX(2) << target, 0.0).finished();
  s.uref = Cart::holdingInput(target);
  s.Pdiag = VecX::Ones(2);
  s.Rdiag = VecX::Constant(1, 1e-2);
  s.softWeight = softWeight;
  return s;
}

}  // namespace tubempc::testing
