// A continuous stirred-tank reactor with an exothermic first-order reaction A -> B, cooled
// through a jacket (Henson and Seborg's benchmark, the reactor of many robust-MPC studies).
// Strongly nonlinear: the Arrhenius rate k0 exp(-E/(R T)) couples the two states, and the
// operating point (C_A, T) = (C_A0, 350 K), C_A0 = 0.5 mol/L, T_c = 300 K for the defaults,
// is open-loop unstable.
//   state x: x1 = C_A - C_A0 [mol/L], x2 = T - 350 [K] (deviations from the operating point)
//   input u: u1 = T_c, the coolant temperature [K]: it enters T' linearly (constant G)
//   disturbance w: w1 inlet concentration deviation [mol/L], w2 inlet temperature
//                  deviation [K], both entering through the feed q/V
// Time is in minutes.
#pragma once
#include <cmath>

#include "tubempc/core/error.hpp"
#include "tubempc/model/system.hpp"

namespace tubempc {

struct CstrParams {
  double q = 100.0;        ///< feed flow [L/min]
  double V = 100.0;        ///< reactor volume [L]
  double CAf = 1.0;        ///< feed concentration [mol/L]
  double Tf = 350.0;       ///< feed temperature [K]
  double k0 = 7.2e10;      ///< pre-exponential factor [1/min]
  double EoverR = 8750.0;  ///< activation temperature E/R [K]
  double dH = 5.0e4;       ///< heat of reaction -dH [J/mol]
  double rho = 1000.0;     ///< density [g/L]
  double cp = 0.239;       ///< heat capacity [J/(g K)]
  double UA = 5.0e4;       ///< jacket heat transfer [J/(min K)]
  double TcLo = 280.0;     ///< coolant temperature range [K]
  double TcHi = 320.0;
  double Tmax = 360.0;  ///< runaway limit T <= Tmax [K]
  double CAmin = 0.2;   ///< C_A >= CAmin [mol/L] (conversion limit)
  double wCA = 0.02;    ///< W semi-axis on the feed concentration [mol/L]
  double wT = 1.0;      ///< W semi-axis on the feed temperature [K]
};

class Cstr {
 public:
  static constexpr int nx = 2, nu = 1, nw = 2;
  static constexpr const char* kName = "cstr";
  static constexpr double kT0 = 350.0;  ///< the operating temperature [K]

  explicit Cstr(const CstrParams& p = {}) : p_(p) {
    for (double v : {p.q, p.V, p.CAf, p.Tf, p.k0, p.EoverR, p.dH, p.rho, p.cp, p.UA, p.wCA, p.wT})
      if (!(std::isfinite(v) && v > 0.0))
        throw InvalidInput("cstr: every physical parameter must be positive and finite");
    const double j = p.UA / (p.V * p.rho * p.cp), fv = p.q / p.V;
    // C_A at rest at T = 350 K: feed in = reaction out.
    ca0_ = fv * p.CAf / (fv + p.k0 * std::exp(-p.EoverR / kT0));
    sys_.G.setZero();
    sys_.G(1, 0) = j;
    sys_.U.lo = Vec<nu>::Constant(p.TcLo);
    sys_.U.hi = Vec<nu>::Constant(p.TcHi);
    sys_.X.C = MatX<nx>::Zero(nx, 2);
    sys_.X.c = VecX(2);
    sys_.X.C(1, 0) = 1.0;  // T - 350 <= Tmax - 350
    sys_.X.c(0) = p.Tmax - kT0;
    sys_.X.C(0, 1) = -1.0;  // -(C_A - C_A0) <= C_A0 - CAmin
    sys_.X.c(1) = ca0_ - p.CAmin;
    sys_.W.q.setZero();
    sys_.W.Q = Vec<nw>(p.wCA * p.wCA, p.wT * p.wT).asDiagonal();
    validate(sys_, kName);
  }

  /// f(x, w): everything but the coolant term G u, generic in the scalar type.
  template <class T>
  void f(const Vec<nx, T>& x, const Vec<nw, T>& w, Vec<nx, T>& out) const {
    using std::exp;
    const double fv = p_.q / p_.V, j = p_.UA / (p_.V * p_.rho * p_.cp);
    const T CA = x(0) + ca0_, Temp = x(1) + kT0;
    const T r = p_.k0 * exp(-p_.EoverR / Temp) * CA;  // reaction rate [mol/(L min)]
    out(0) = fv * (p_.CAf + w(0) - CA) - r;
    out(1) = fv * (p_.Tf + w(1) - Temp) + p_.dH / (p_.rho * p_.cp) * r - j * Temp;
  }

  const SystemData<nx, nu, nw>& system() const { return sys_; }
  const CstrParams& params() const { return p_; }
  /// The operating concentration C_A0 [mol/L] (x1 = 0).
  double operatingConcentration() const { return ca0_; }
  /// The coolant temperature that holds the operating point (300 K for the defaults).
  Vec<nu> equilibriumInput() const {
    Vec<nx> z = Vec<nx>::Zero(), fz;
    f<double>(z, Vec<nw>::Zero(), fz);
    return Vec<nu>::Constant(-fz(1) / sys_.G(1, 0));
  }

 private:
  CstrParams p_;
  double ca0_ = 0.5;
  SystemData<nx, nu, nw> sys_;
};

static_assert(InputAffineModel<Cstr>);

}  // namespace tubempc
