// Tube MPC for a model of your own, built against the installed package (docs/install.md):
// a Duffing oscillator pushed to x1 = 0.8 next to the wall x1 <= 1, under an adversarial
// disturbance. Exits 0 when the closed loop kept the wall, the input box and its tubes.
// `my_controller S` scales the disturbance by S: past 1 it leaves W, where nothing is promised.
#include <cstdio>
#include <cstdlib>

#include "tubempc/control/tube_controller.hpp"
#include "tubempc/control/tube_init.hpp"
#include "tubempc/model/equilibrium.hpp"
#include "tubempc/ocp/terminal_ingredients.hpp"
#include "tubempc/sim/closed_loop.hpp"
#include "tubempc/tube/auto_bounder.hpp"

using namespace tubempc;

// x1' = x2, x2' = -x1 - x1^3 - 0.4 x2 + u + w with |u| <= 4, x1 <= 1, |w| <= 0.3.
struct Duffing {
  static constexpr int nx = 2, nu = 1, nw = 1;
  static constexpr const char* kName = "duffing";
  SystemData<nx, nu, nw> sys;
  Duffing() {
    sys.G(1, 0) = 1.0;
    sys.U.lo << -4.0;
    sys.U.hi << 4.0;
    sys.X.C = MatX<nx>::Zero(nx, 1);
    sys.X.C(0, 0) = 1.0;
    sys.X.c = VecX::Constant(1, 1.0);
    sys.W.q.setZero();
    sys.W.Q << 0.3 * 0.3;
    validate(sys, kName);
  }
  template <class T>  // f(x, w): generic in the scalar type (derivatives, bounds)
  void f(const Vec<nx, T>& x, const Vec<nw, T>& w, Vec<nx, T>& out) const {
    out(0) = x(1);
    out(1) = -x(0) - x(0) * x(0) * x(0) - 0.4 * x(1) + w(0);
  }
  const SystemData<nx, nu, nw>& system() const { return sys; }
};

int main(int argc, char** argv) {
  using Dyn = TubeDynamics<Duffing, AutoBounder<Duffing>>;
  const Duffing m;
  const VecX x0 = VecX::Zero(2), xref = (VecX(2) << 0.8, 0.0).finished();
  TubeOcpSettings s;  // 10 intervals of 0.1 s, 2 RK4 steps each
  s.N = 10, s.steps = 2, s.dt = 0.1, s.Kstep = 0.02, s.inputBackoff = 0.02;
  s.stateBackoff = 0.005, s.xref = xref, s.uref = equilibriumInput(m, Vec<2>(xref));
  s.Pdiag = (VecX(2) << 10.0, 0.1).finished(), s.Rdiag = VecX::Constant(1, 1e-2);
  s.PT = lqrTerminalWeight(m, xref, s.uref, MatXX(s.Pdiag.asDiagonal()), MatXX::Identity(1, 1));
  const TubeOcp<Dyn> ocp(Dyn(m, AutoBounder<Duffing>(m)), s);

  RtiOptions rti;  // every node's Q positive definite, a merit line search, the relaxed QP
  rti.rolloutNodes = rti.meritLineSearch = rti.relaxInfeasible = true;
  TubeControllerOptions opt;
  opt.iterations = 2, opt.perInterval = 100;  // certification on a 1 ms grid
  TubeController<Dyn> ctrl(ocp, rti, opt);

  CeOcpSettings ce;  // the certainty-equivalent start guess of the tube's centre
  ce.N = s.N, ce.steps = s.steps, ce.dt = s.dt, ce.xref = xref, ce.uref = s.uref;
  ce.Pdiag = s.Pdiag, ce.Rdiag = s.Rdiag;
  PublishedTube<2, 1> start = ctrl.makeBuffer();
  ctrl.initialise(x0, ceCentreInputs(CeOcp<Duffing>(m, ce), x0, s.N), &start);

  ClosedLoopOptions run;  // 4 s on a 20 us low level, the disturbance pushing outwards
  run.duration = 4.0, run.disturbance = SimDisturbance::Adversarial;
  run.scale = argc > 1 ? atof(argv[1]) : 1;
  const RunResult r = runTubeLoop(ctrl, start, x0, xref, LoopTiming{0.1, 0.01}, run);
  std::printf(
      "closest to the wall %.3f, tube exits %d (largest ratio %.3f), input violations %d,"
      " fallbacks %d of %d samples, final error %.3f\n",
      -r.maxExcess, r.tubeExits, r.maxTubeRatio, r.inputViolations, r.fallbacks, r.samples,
      r.finalError);
  return r.maxExcess <= 0 && r.tubeExits == 0 && r.inputViolations == 0 ? 0 : 1;
}
