// The planar vertical take-off and landing aircraft (PVTOL): a rigid body in the vertical
// plane with a thrust along its body axis and a rolling moment. Its input gain turns with the
// attitude, x' = f(x, w) + G(x) u (method section 11): the model that needs state-dependent
// input gains.
//   state x: x1 = horizontal position [m], x2 = height [m], x3 = roll angle theta [rad],
//            x4, x5 = horizontal and vertical velocity [m/s], x6 = roll rate [rad/s]
//   input u: u1 = thrust per unit mass [m/s^2], u2 = rolling moment per unit inertia [rad/s^2]
//   disturbance w: w1, w2 = horizontal and vertical gust accelerations [m/s^2]
//   x4' = -sin(theta) u1 + eps cos(theta) u2 - c x4 + w1
//   x5' =  cos(theta) u1 + eps sin(theta) u2 - g - c x5 + w2
//   x6' =  u2
// eps couples the rolling moment into the translation (the classic non-minimum-phase PVTOL);
// c is a linear drag. The constraint is a wall x1 <= wall.
#pragma once
#include <cmath>

#include "tubempc/core/error.hpp"
#include "tubempc/model/system.hpp"

namespace tubempc {

struct PvtolParams {
  double g = 9.81;          ///< gravity [m/s^2]
  double eps = 0.1;         ///< rolling-moment coupling [m]
  double drag = 0.1;        ///< linear drag [1/s]
  double thrustMin = 2.0;   ///< u1 >= thrustMin [m/s^2]
  double thrustMax = 18.0;  ///< u1 <= thrustMax [m/s^2]
  double momentMax = 10.0;  ///< |u2| <= momentMax [rad/s^2]
  double wall = 3.1;        ///< x1 <= wall [m]
  double w1 = 0.1;          ///< |w1| <= w1 [m/s^2]
  double w2 = 0.3;          ///< |w2| <= w2 [m/s^2]
};

class Pvtol {
 public:
  static constexpr int nx = 6, nu = 2, nw = 2;
  static constexpr const char* kName = "pvtol";

  explicit Pvtol(const PvtolParams& p = {}) : p_(p) {
    for (double v : {p.g, p.thrustMax, p.momentMax, p.w1, p.w2})
      if (!(std::isfinite(v) && v > 0)) throw InvalidInput("pvtol: g, maxima and W must be > 0");
    if (!(std::isfinite(p.thrustMin) && p.thrustMin >= 0 && p.thrustMin < p.g && p.thrustMax > p.g))
      throw InvalidInput("pvtol: need 0 <= thrust_min < g < thrust_max (it must hover)");
    if (!(std::isfinite(p.eps) && std::isfinite(p.drag) && p.drag >= 0 && std::isfinite(p.wall)))
      throw InvalidInput("pvtol: eps, drag and wall must be finite, drag >= 0");
    sys_.U.lo = (Vec<nu>() << p.thrustMin, -p.momentMax).finished();
    sys_.U.hi = (Vec<nu>() << p.thrustMax, p.momentMax).finished();
    sys_.X.C = MatX<nx>::Zero(nx, 1);
    sys_.X.C(0, 0) = 1.0;  // x1 <= wall
    sys_.X.c = VecX::Constant(1, p.wall);
    sys_.W.q.setZero();
    sys_.W.Q = Vec<nw>(p.w1 * p.w1, p.w2 * p.w2).asDiagonal();
    validate(sys_, kName);  // G stays zero: the gain is inputGain()
  }

  /// f(x, w): everything but G(x) u, generic in the scalar type.
  template <class T>
  void f(const Vec<nx, T>& x, const Vec<nw, T>& w, Vec<nx, T>& out) const {
    out(0) = x(3);
    out(1) = x(4);
    out(2) = x(5);
    out(3) = w(0) - p_.drag * x(3);
    out(4) = w(1) - p_.drag * x(4) - p_.g;
    out(5) = T(0.0);
  }

  /// G(x): the thrust along the body axis, the moment's coupling eps, generic like f.
  template <class T>
  void inputGain(const Vec<nx, T>& x, Mat<nx, nu, T>& G) const {
    using std::cos;
    using std::sin;
    const T s = sin(x(2)), c = cos(x(2));
    for (int i = 0; i < nx; ++i) G(i, 0) = G(i, 1) = T(0.0);
    G(3, 0) = -s;
    G(3, 1) = p_.eps * c;
    G(4, 0) = c;
    G(4, 1) = p_.eps * s;
    G(5, 1) = T(1.0);
  }

  const SystemData<nx, nu, nw>& system() const { return sys_; }
  const PvtolParams& params() const { return p_; }

 private:
  PvtolParams p_;
  SystemData<nx, nu, nw> sys_;
};

static_assert(StateInputGain<Pvtol>);

}  // namespace tubempc
