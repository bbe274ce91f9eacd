// The quadrotor of the paper (method section 6, Table I): a 10-state input-affine model
// of a quadrotor in a linearised attitude loop.
//   state x: x1..x3 position [m], x4..x6 velocity [m/s], x7, x8 pitch and roll [rad],
//            x9, x10 pitch and roll rates of the attitude loop [rad/s]
//   input u: u1, u2 pitch and roll commands [rad], u3 thrust [m/s^2 / kT]
//   disturbance w: wind velocity added to the position rates [m/s]
#pragma once
#include <cmath>

#include "tubempc/model/system.hpp"

namespace tubempc {

struct QuadrotorParams {
  double d0 = 10.0;                                    ///< attitude-loop stiffness
  double d1 = 8.0;                                     ///< attitude-loop damping
  double n0 = 10.0;                                    ///< attitude-loop input gain
  double kT = 0.91;                                    ///< thrust coefficient
  double g = 9.8;                                      ///< gravity [m/s^2]
  double wall = 4.0;                                   ///< state constraint x1 <= wall [m]
  double tiltLimit = M_PI / 9;                         ///< |u1|, |u2| <= tiltLimit [rad]
  VecX Qw = (VecX(3) << 0.01, 0.09, 0.25).finished();  ///< diagonal of Q_w (wind), q_w = 0
};

class Quadrotor {
 public:
  static constexpr int nx = 10, nu = 3, nw = 3;
  static constexpr const char* kName = "quadrotor";

  explicit Quadrotor(const QuadrotorParams& p = {});

  /// f(x, w) of method section 6, generic in the scalar type.
  template <class T>
  void f(const Vec<nx, T>& x, const Vec<nw, T>& w, Vec<nx, T>& out) const {
    using std::tan;
    const double g = p_.g, d0 = p_.d0, d1 = p_.d1;
    out(0) = x(3) + w(0);
    out(1) = x(4) + w(1);
    out(2) = x(5) + w(2);
    out(3) = g * tan(x(6));
    out(4) = g * tan(x(7));
    out(5) = T(-g);
    out(6) = -d1 * x(6) + x(8);
    out(7) = -d1 * x(7) + x(9);
    out(8) = -d0 * x(6);
    out(9) = -d0 * x(7);
  }

  const SystemData<nx, nu, nw>& system() const { return sys_; }
  const QuadrotorParams& params() const { return p_; }

  /// The hover input u = (0, 0, g / kT) that holds any position at rest.
  Vec<nu> hoverInput() const { return Vec<nu>(0.0, 0.0, p_.g / p_.kT); }
  /// The equilibrium input at a state at rest (model/equilibrium.hpp): the hover input.
  Vec<nu> equilibriumInput(const Vec<nx>&) const { return hoverInput(); }

 private:
  QuadrotorParams p_;
  SystemData<nx, nu, nw> sys_;
};

static_assert(InputAffineModel<Quadrotor>);

}  // namespace tubempc
