// The quadrotor's model and controller settings from a scenario configuration.
#include "tubempc/config/quadrotor_from_config.hpp"

#include "tubempc/ocp/terminal_ingredients.hpp"

namespace tubempc {

QuadrotorParams quadrotorParams(const ModelConfig& c) {
  if (c.name != "quadrotor")
    throw InvalidInput("model.name: unknown model '" + c.name + "' (available: quadrotor)");
  QuadrotorParams p;
  p.d0 = c.d0;
  p.d1 = c.d1;
  p.n0 = c.n0;
  p.kT = c.kT;
  p.g = c.g;
  p.wall = c.wall;
  p.tiltLimit = c.tiltLimit;
  if (c.Qw.size() != 3) throw InvalidInput("model.Qw: expected 3 entries");
  p.Qw = c.Qw;
  return p;
}

CeOcpSettings ceSettings(const ScenarioConfig& c, const Quadrotor& m) {
  CeOcpSettings s;
  s.N = c.ce.loop.N;
  s.steps = c.ce.loop.steps;
  s.dt = c.ce.loop.dt;
  s.xref = c.task.xref;
  s.uref = m.hoverInput();
  s.Pdiag = c.task.Pdiag;
  s.Rdiag = c.ce.loop.Rdiag;
  return s;
}

TubeOcpSettings tubeSettings(const ScenarioConfig& c, const Quadrotor& m) {
  const TubeConfig& t = c.tube;
  TubeOcpSettings s;
  s.N = t.loop.N;
  s.steps = t.loop.steps;
  s.dt = t.loop.dt;
  s.eps = t.eps;
  s.xref = c.task.xref;
  s.uref = m.hoverInput();
  s.Pdiag = c.task.Pdiag;
  s.Rdiag = t.loop.Rdiag;
  s.wLambdaKappa = t.wLambdaKappa;
  s.wK = t.wK;
  s.lambdaMin = t.lambdaMin;
  s.lambdaMax = t.lambdaMax;
  s.kappaMin = t.kappaMin;
  s.kappaMax = t.kappaMax;
  s.Kmax = t.Kmax;
  s.inputBackoff = t.inputBackoff;
  s.stateBackoff = t.stateBackoff;
  if (t.terminalLqr) {
    const MatXX Q = MatXX(c.task.Pdiag.asDiagonal()) +
                    t.lqrStateWeight * MatXX::Identity(Quadrotor::nx, Quadrotor::nx);
    const MatXX R = t.lqrInputWeight * MatXX::Identity(Quadrotor::nu, Quadrotor::nu);
    s.PT = lqrTerminalWeight(m, c.task.xref, s.uref, Q, R);
  }
  if (t.braking.enabled)
    s.tail = brakingTail(m, c.task.xref, s.uref, t.braking.input, t.braking.horizon,
                         t.braking.points, t.braking.margin);
  return s;
}

RtiOptions tubeRtiOptions() {
  RtiOptions o;
  o.rolloutNodes = true;  // every node Q positive definite (spec 8.1)
  o.meritLineSearch = true;
  return o;
}

}  // namespace tubempc
