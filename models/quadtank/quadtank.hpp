// Johansson's quadruple-tank process (IEEE TCST 2000), a standard benchmark of nonlinear
// and robust MPC: four tanks, two pumps; each pump feeds one lower tank and, through a
// valve split gamma, the upper tank diagonally across, which drains into the other lower
// tank. Outflows follow Torricelli's law a sqrt(2 g h): the nonlinearity, whose curvature
// grows without bound as a tank empties.
//   state x: x1..x4 levels h1..h4 [cm] (h1, h2 lower, h3, h4 upper tanks)
//   input u: u1, u2 pump voltages [V]: they enter linearly (constant G)
//   disturbance w: w1, w2 unmeasured in/outflows of the lower tanks [cm^3/s]
// Time is in seconds. Parameters: the minimum-phase setting P- of the paper.
#pragma once
#include <array>
#include <cmath>

#include "tubempc/core/error.hpp"
#include "tubempc/model/system.hpp"

namespace tubempc {

struct QuadTankParams {
  VecX A = (VecX(4) << 28.0, 32.0, 28.0, 32.0).finished();      ///< tank cross-sections [cm^2]
  VecX a = (VecX(4) << 0.071, 0.057, 0.071, 0.057).finished();  ///< outlet cross-sections [cm^2]
  double g = 981.0;                                             ///< gravity [cm/s^2]
  double k1 = 3.33, k2 = 3.35;                                  ///< pump gains [cm^3/(V s)]
  double gamma1 = 0.7, gamma2 = 0.6;                            ///< valve splits to the lower tanks
  double uMax = 6.0;                                            ///< pump voltages in [0, uMax] [V]
  double hMax = 20.0;                                           ///< every level <= hMax [cm]
  double hMin = 0.5;                                            ///< every level >= hMin [cm]
  double wFlow = 0.5;  ///< W semi-axis per lower tank [cm^3/s]
};

class QuadTank {
 public:
  static constexpr int nx = 4, nu = 2, nw = 2;
  static constexpr const char* kName = "quadtank";

  explicit QuadTank(const QuadTankParams& p = {}) : p_(p) {
    if (p.A.size() != 4 || p.a.size() != 4)
      throw InvalidInput("quadtank: A and a need one entry per tank (4)");
    for (int i = 0; i < 4; ++i)
      if (!(p.A[i] > 0 && p.a[i] > 0 && std::isfinite(p.A[i]) && std::isfinite(p.a[i])))
        throw InvalidInput("quadtank: tank and outlet areas must be positive");
    if (!(p.g > 0 && p.k1 > 0 && p.k2 > 0 && p.uMax > 0 && p.wFlow > 0))
      throw InvalidInput("quadtank: g, k1, k2, uMax and wFlow must be positive");
    if (!(p.gamma1 > 0 && p.gamma1 < 1 && p.gamma2 > 0 && p.gamma2 < 1))
      throw InvalidInput("quadtank: the valve splits must lie in (0, 1)");
    if (!(p.hMin > 0 && p.hMin < p.hMax)) throw InvalidInput("quadtank: need 0 < hMin < hMax");
    sys_.G.setZero();
    sys_.G(0, 0) = p.gamma1 * p.k1 / p.A[0];
    sys_.G(1, 1) = p.gamma2 * p.k2 / p.A[1];
    sys_.G(2, 1) = (1 - p.gamma2) * p.k2 / p.A[2];
    sys_.G(3, 0) = (1 - p.gamma1) * p.k1 / p.A[3];
    sys_.U.lo = Vec<nu>::Zero();
    sys_.U.hi = Vec<nu>::Constant(p.uMax);
    sys_.X.C = MatX<nx>::Zero(nx, 8);
    sys_.X.c = VecX(8);
    for (int i = 0; i < 4; ++i) {
      sys_.X.C(i, i) = 1.0;  // h_i <= hMax
      sys_.X.c(i) = p.hMax;
      sys_.X.C(i, 4 + i) = -1.0;  // -h_i <= -hMin
      sys_.X.c(4 + i) = -p.hMin;
    }
    sys_.W.q.setZero();
    sys_.W.Q = Vec<nw>::Constant(p.wFlow * p.wFlow).asDiagonal();
    validate(sys_, kName);
  }

  /// f(x, w): the outflows and the disturbance, generic in the scalar type.
  template <class T>
  void f(const Vec<nx, T>& x, const Vec<nw, T>& w, Vec<nx, T>& out) const {
    using std::sqrt;
    T q[4];
    for (int i = 0; i < 4; ++i) q[i] = p_.a[i] * sqrt(2.0 * p_.g * x(i));  // outflow [cm^3/s]
    out(0) = (q[2] - q[0] + w(0)) / p_.A[0];
    out(1) = (q[3] - q[1] + w(1)) / p_.A[1];
    out(2) = -q[2] / p_.A[2];
    out(3) = -q[3] / p_.A[3];
  }

  const SystemData<nx, nu, nw>& system() const { return sys_; }
  const QuadTankParams& params() const { return p_; }
  /// The pump voltages that hold the lower levels (h1, h2) at rest, and the upper levels
  /// that go with them (the steady state of f + G u = 0 with w = 0).
  /// Throws InvalidInput when that needs a negative voltage.
  void equilibrium(double h1, double h2, Vec<nx>& x, Vec<nu>& u) const {
    const double g1 = p_.gamma1 * p_.k1, g2 = p_.gamma2 * p_.k2;
    const double c1 = (1 - p_.gamma1) * p_.k1, c2 = (1 - p_.gamma2) * p_.k2;
    const double q1 = p_.a[0] * std::sqrt(2 * p_.g * h1), q2 = p_.a[1] * std::sqrt(2 * p_.g * h2);
    // g1 u1 + c2 u2 = q1, c1 u1 + g2 u2 = q2: each lower tank's total inflow is its outflow.
    const double det = g1 * g2 - c1 * c2;
    u(0) = (g2 * q1 - c2 * q2) / det;
    u(1) = (g1 * q2 - c1 * q1) / det;
    if (!(u(0) >= 0 && u(1) >= 0))
      throw InvalidInput("quadtank: these lower levels need a negative pump voltage");
    const double s3 = c2 * u(1) / p_.a[2], s4 = c1 * u(0) / p_.a[3];
    x << h1, h2, s3 * s3 / (2 * p_.g), s4 * s4 / (2 * p_.g);
  }

 private:
  QuadTankParams p_;
  SystemData<nx, nu, nw> sys_;
};

static_assert(InputAffineModel<QuadTank>);

}  // namespace tubempc
