// A pendulum driven by a torque at its pivot: the model of docs/tutorial.md ("your own model
// in 15 minutes"), kept as a test of the tutorial.
//   state x: x1 = angle from hanging down [rad], x2 = angular rate [rad/s]
//   input u: u1 = torque at the pivot [N m]: it enters x2' linearly (constant G)
//   disturbance w: w1 = an unknown torque-like acceleration [rad/s^2]
#pragma once
#include <cmath>

#include "tubempc/core/error.hpp"
#include "tubempc/model/system.hpp"

namespace tubempc {

struct PendulumParams {
  double g = 9.81;         ///< gravity [m/s^2]
  double length = 0.5;     ///< [m]
  double mass = 1.0;       ///< [kg]
  double damping = 0.1;    ///< viscous friction at the pivot [N m s]
  double torqueMax = 8.0;  ///< |u| <= torqueMax [N m]
  double angleMax = 1.1;   ///< x1 <= angleMax [rad]
  double wMax = 0.5;       ///< |w| <= wMax [rad/s^2]
};

class Pendulum {
 public:
  static constexpr int nx = 2, nu = 1, nw = 1;
  static constexpr const char* kName = "pendulum";

  explicit Pendulum(const PendulumParams& p = {}) : p_(p) {
    for (double v : {p.g, p.length, p.mass, p.torqueMax, p.wMax})
      if (!(std::isfinite(v) && v > 0)) throw InvalidInput("pendulum: parameters must be > 0");
    const double inertia = p.mass * p.length * p.length;
    sys_.G(1, 0) = 1.0 / inertia;
    sys_.U.lo = Vec<nu>::Constant(-p.torqueMax);
    sys_.U.hi = Vec<nu>::Constant(p.torqueMax);
    sys_.X.C = MatX<nx>::Zero(nx, 1);
    sys_.X.C(0, 0) = 1.0;  // x1 <= angleMax
    sys_.X.c = VecX::Constant(1, p.angleMax);
    sys_.W.q.setZero();
    sys_.W.Q = Mat<nw, nw>::Constant(p.wMax * p.wMax);
    validate(sys_, kName);
  }

  /// f(x, w): everything but the torque term G u, generic in the scalar type.
  template <class T>
  void f(const Vec<nx, T>& x, const Vec<nw, T>& w, Vec<nx, T>& out) const {
    using std::sin;
    const double inertia = p_.mass * p_.length * p_.length;
    out(0) = x(1);
    out(1) = -p_.g / p_.length * sin(x(0)) - p_.damping / inertia * x(1) + w(0);
  }

  const SystemData<nx, nu, nw>& system() const { return sys_; }

 private:
  PendulumParams p_;
  SystemData<nx, nu, nw> sys_;
};

static_assert(InputAffineModel<Pendulum>);

}  // namespace tubempc
