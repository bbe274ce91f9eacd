// A chemostat (continuous stirred bioreactor) with the dilution rate as its input: biomass
// grows on a limiting substrate with Monod kinetics. The dilution rate multiplies the
// concentrations, so the input gain depends on the state, x' = f(x, w) + G(x) u
// (docs/method.md, section 11; added along docs/tutorial.md by a usability trial).
//   state x: x1 = biomass concentration X [g/L], x2 = substrate concentration S [g/L]
//   input u: u1 = dilution rate D [1/h]
//   disturbance w: w1 = variation of the growth rate [g/(L h)], w2 = of the substrate feed
//                  [g/(L h)]
//   x1' =  mu(x2) x1 + w1        - D x1
//   x2' = -mu(x2) x1 / Y + w2    + D (S_in - x2),    mu(S) = mu_max S / (K_s + S)
// so G(x) = [-x1; S_in - x2]. Steady states: D = mu(S), X = Y (S_in - S). The constraint is
// an effluent limit on the residual substrate, x2 <= S_max. Time in hours.
#pragma once
#include <cmath>

#include "tubempc/core/error.hpp"
#include "tubempc/model/system.hpp"

namespace tubempc {

struct ChemostatParams {
  double muMax = 0.5;  ///< maximal specific growth rate [1/h]
  double Ks = 0.2;     ///< Monod half-saturation constant [g/L]
  double yield = 0.5;  ///< biomass yield Y [g biomass / g substrate]
  double sIn = 10.0;   ///< substrate concentration of the feed [g/L]
  double dMin = 0.05;  ///< D >= dMin [1/h]
  double dMax = 0.45;  ///< D <= dMax [1/h]
  double sMax = 0.81;  ///< x2 <= sMax, the effluent limit [g/L]
  double w1 = 0.03;    ///< |w1| <= w1, growth variation [g/(L h)]
  double w2 = 0.06;    ///< |w2| <= w2, feed variation [g/(L h)]
};

class Chemostat {
 public:
  static constexpr int nx = 2, nu = 1, nw = 2;
  static constexpr const char* kName = "chemostat";

  explicit Chemostat(const ChemostatParams& p = {}) : p_(p) {
    for (double v : {p.muMax, p.Ks, p.yield, p.sIn, p.dMax, p.sMax, p.w1, p.w2})
      if (!(std::isfinite(v) && v > 0))
        throw InvalidInput("chemostat: mu_max, K_s, yield, S_in, D_max, S_max and W must be > 0");
    if (!(std::isfinite(p.dMin) && p.dMin >= 0 && p.dMin < p.dMax))
      throw InvalidInput("chemostat: need 0 <= D_min < D_max");
    if (!(p.sMax < p.sIn)) throw InvalidInput("chemostat: need S_max < S_in");
    sys_.U.lo = Vec<nu>::Constant(p.dMin);
    sys_.U.hi = Vec<nu>::Constant(p.dMax);
    sys_.X.C = MatX<nx>::Zero(nx, 1);
    sys_.X.C(1, 0) = 1.0;  // x2 <= S_max
    sys_.X.c = VecX::Constant(1, p.sMax);
    sys_.W.q.setZero();
    sys_.W.Q = Vec<nw>(p.w1 * p.w1, p.w2 * p.w2).asDiagonal();
    validate(sys_, kName);  // G stays zero: the gain is inputGain()
  }

  /// Monod's specific growth rate mu(S), generic in the scalar type.
  template <class T>
  T growth(const T& s) const {
    return p_.muMax * s / (p_.Ks + s);
  }

  /// f(x, w): growth and consumption, everything but G(x) u.
  template <class T>
  void f(const Vec<nx, T>& x, const Vec<nw, T>& w, Vec<nx, T>& out) const {
    const T r = growth(x(1)) * x(0);
    out(0) = r + w(0);
    out(1) = -r / p_.yield + w(1);
  }

  /// G(x): the dilution rate washes biomass out and feeds substrate in.
  template <class T>
  void inputGain(const Vec<nx, T>& x, Mat<nx, nu, T>& G) const {
    G(0, 0) = -x(0);
    G(1, 0) = p_.sIn - x(1);
  }

  /// The steady state at dilution rate d (< mu(S_in)): S = K_s d / (mu_max - d),
  /// X = Y (S_in - S).
  Vec<nx> steadyState(double d) const {
    const double s = p_.Ks * d / (p_.muMax - d);
    return Vec<nx>(p_.yield * (p_.sIn - s), s);
  }

  const SystemData<nx, nu, nw>& system() const { return sys_; }
  const ChemostatParams& params() const { return p_; }

 private:
  ChemostatParams p_;
  SystemData<nx, nu, nw> sys_;
};

static_assert(StateInputGain<Chemostat>);

}  // namespace tubempc
