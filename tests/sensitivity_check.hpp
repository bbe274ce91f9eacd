// The RK4 sensitivities of an ODE against central finite differences of the same integrator:
// they are the exact derivatives of the discrete map (integrator/rk4_sensitivity.hpp).
#pragma once
#include <gtest/gtest.h>

#include <algorithm>

#include "test_util.hpp"
#include "tubempc/integrator/rk4_sensitivity.hpp"

namespace tubempc::testing {

/// `dyn(x, u, xdot, J)` is the ODE with its Jacobian J = [f_x f_u] (nx x (nx + nu)); `steps` RK4
/// steps of h from x0 under u. The sensitivities must match finite differences to `tol`
/// (relative to the largest entry), the state the integration without them to 1e-12.
template <class Dyn>
void checkSensitivities(const Dyn& dyn, int nx, int nu, const VecX& x0, const VecX& u, double h,
                        int steps, double tol) {
  Rk4Sensitivity rk(nx, nu);
  VecX x = x0;
  MatXX X = MatXX::Zero(nx, nx + nu);
  X.leftCols(nx).setIdentity();
  for (int s = 0; s < steps; ++s) ASSERT_TRUE(rk.step(dyn, x, X, u, h));
  auto flow = [&](const Eigen::VectorXd& xu) {
    VecX xx = xu.head(nx);
    const VecX uu = xu.tail(nu);
    for (int s = 0; s < steps; ++s) rk.step(dyn, xx, uu, h);
    return Eigen::VectorXd(xx);
  };
  Eigen::VectorXd xu(nx + nu);
  xu << x0, u;
  EXPECT_LT((flow(xu) - x).norm(), 1e-12 * (1 + x.norm()));  // same integrator
  const MatXX F = fdJacobian(flow, xu, 1e-6);
  const double rel = (F - X).cwiseAbs().maxCoeff() / std::max(1.0, F.cwiseAbs().maxCoeff());
  EXPECT_LT(rel, tol);
}

}  // namespace tubempc::testing
