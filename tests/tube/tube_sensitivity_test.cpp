// The RK4 sensitivities of the quadrotor's tube ODE (65 states, 35 controls: the paper's tube
// OCP) against finite differences of the same integrator (tests/sensitivity_check.hpp); the
// integrator's own tests run on a small system (tests/integrator/).
#include <gtest/gtest.h>

#include "quadrotor/bounder.hpp"
#include "sensitivity_check.hpp"
#include "support/quadrotor_instances.hpp"  // the shared instances
#include "tubempc/ocp/tube_ocp.hpp"

using namespace tubempc;

TEST(TubeSensitivity, QuadrotorTubeOdeMatchesFiniteDifferences) {
  using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;
  Quadrotor m;
  QuadrotorBounder b(m);
  TubeOcpSettings s;
  s.xref = VecX::Zero(10);
  s.uref = m.hoverInput();
  s.Pdiag = VecX::Ones(10);
  s.Rdiag = VecX::Ones(3);
  TubeOcp<Dyn> p(Dyn(m, b), s);
  std::mt19937_64 rng(3);
  const Mat<10, 10> Q = tubempc::testing::randomSpd<10>(rng, 1e-4, 1e-2);
  Vec<10> q = Vec<10>::LinSpaced(-0.3, 0.3);
  const VecX z = Dyn::Layout::packState(q, Q);
  Mat<3, 10> K = 0.3 * Mat<3, 10>::Random();
  const VecX v = Dyn::Layout::packControls(0.8, 5.0, Vec<3>(0.05, -0.05, 10.0), K);
  const auto dyn = [&](const VecX& x, const VecX& uu, VecX& xd, MatXX* J) {
    return p.dynamics(x, uu, xd, J);
  };
  tubempc::testing::checkSensitivities(dyn, p.dims().nx, p.dims().nu, z, v, 0.2 / 3, 3, 1e-6);
}
