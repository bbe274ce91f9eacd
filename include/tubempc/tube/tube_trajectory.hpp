// A tube over a horizon: piecewise-constant tube controls on `intervals` hold intervals
// of length dt, and the tube state z = (q, vech Q) at every RK4 node (steps per
// interval), so that (7) and (10) can be checked at every integration node (Fix, method section 2).
#pragma once
#include <vector>

#include "tubempc/integrator/rk4.hpp"
#include "tubempc/tube/tube_dynamics.hpp"

namespace tubempc {

template <class Dyn>
struct TubeTrajectory {
  static constexpr int nx = Dyn::nx, nu = Dyn::nu, nz = Dyn::nz, nv = Dyn::nv;
  double dt = 0.0;         ///< hold-interval length [s]
  int steps = 1;           ///< RK4 steps per interval
  std::vector<Vec<nz>> z;  ///< intervals * steps + 1 nodes
  std::vector<Vec<nv>> v;  ///< one control vector per interval

  int intervals() const { return static_cast<int>(v.size()); }
  double h() const { return dt / steps; }
  /// Centre and shape at node n.
  Vec<nx> q(int n) const { return z[n].template head<nx>(); }
  Mat<nx, nx> Q(int n) const {
    Mat<nx, nx> S;
    unpackSym<nx>(z[n].template tail<Dyn::nQ>(), S);
    return S;
  }
};

/// Integrates `steps` RK4 steps of the tube ODE from z0 with controls v, writing the
/// steps + 1 nodes into nodes[0..steps]. False where the tube ODE is undefined.
template <class Dyn>
bool integrateInterval(const Dyn& dyn, const Vec<Dyn::nz>& z0, const Vec<Dyn::nv>& v, double h,
                       int steps, Vec<Dyn::nz>* nodes) {
  const auto F = [&](const Vec<Dyn::nz>& z, Vec<Dyn::nz>& zdot) {
    return dyn.template rhs<double>(z, v, zdot);
  };
  nodes[0] = z0;
  for (int s = 0; s < steps; ++s)
    if (!rk4Step<Dyn::nz>(F, nodes[s], h, nodes[s + 1])) return false;
  return true;
}

}  // namespace tubempc
