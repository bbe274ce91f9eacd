// The quadrotor's model and controller settings from a scenario configuration.
#include "tubempc/config/quadrotor_from_config.hpp"

#include "tubempc/model/quadrotor_bounder.hpp"
#include "tubempc/ocp/terminal_ingredients.hpp"
#include "tubempc/sim/quadrotor_instances.hpp"  // the shared instances
#include "tubempc/tube/invariant_set.hpp"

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

namespace {
// The fields both OCP settings share: discretisation, task, input weight.
template <class S>
S loopSettings(const LoopConfig& l, const ScenarioConfig& c, const Quadrotor& m) {
  S s;
  s.N = l.N;
  s.steps = l.steps;
  s.dt = l.dt;
  s.xref = c.task.xref;
  s.uref = m.hoverInput();
  s.Pdiag = c.task.Pdiag;
  s.Rdiag = l.Rdiag;
  return s;
}

// The hover LQR cost-to-go of [tube]'s weights (both controllers' terminal cost).
MatXX hoverLqrWeight(const ScenarioConfig& c, const Quadrotor& m, const VecX& uref) {
  const TubeConfig& t = c.tube;
  const MatXX Q = MatXX(c.task.Pdiag.asDiagonal()) +
                  t.lqrStateWeight * MatXX::Identity(Quadrotor::nx, Quadrotor::nx);
  const MatXX R = t.lqrInputWeight * MatXX::Identity(Quadrotor::nu, Quadrotor::nu);
  return lqrTerminalWeight(m, c.task.xref, uref, Q, R);
}
}  // namespace

CeOcpSettings ceSettings(const ScenarioConfig& c, const Quadrotor& m) {
  return loopSettings<CeOcpSettings>(c.ce.loop, c, m);
}

CeOcpSettings ceControllerSettings(const ScenarioConfig& c, const Quadrotor& m) {
  CeOcpSettings s = ceSettings(c, m);
  s.softWeight = c.ce.softWeight;
  if (c.ce.terminalLqr) s.PT = hoverLqrWeight(c, m, s.uref);
  return s;
}

TubeOcpSettings tubeSettings(const ScenarioConfig& c, const Quadrotor& m) {
  const TubeConfig& t = c.tube;
  TubeOcpSettings s = loopSettings<TubeOcpSettings>(t.loop, c, m);
  s.eps = t.eps;
  s.wLambdaKappa = t.wLambdaKappa;
  s.wK = t.wK;
  s.lambdaMin = t.lambdaMin;
  s.lambdaMax = t.lambdaMax;
  s.kappaMin = t.kappaMin;
  s.kappaMax = t.kappaMax;
  s.Kmax = t.Kmax;
  s.Kstep = t.Kstep;
  s.inputBackoff = t.inputBackoff;
  s.stateBackoff = t.stateBackoff;
  if (t.terminalLqr) s.PT = hoverLqrWeight(c, m, s.uref);
  if (t.braking.enabled)
    s.tail = brakingTail(m, c.task.xref, s.uref, t.braking.input, t.braking.horizon,
                         t.braking.points, t.braking.margin);
  if (t.terminalSet != "none") {
    const InvariantSet<10, 3> set = invariantSet(c, m);
    if (set.status != InvariantStatus::Ok)
      throw InvalidInput(std::string("tube.terminal_set: ") + to_string(set.status));
    using Mode = TubeOcpSettings::TerminalSet::Mode;
    s.terminalSet.mode = t.terminalSet == "hard" ? Mode::Hard : Mode::Soft;
    s.terminalSet.centre = set.xref;
    s.terminalSet.shape = set.Q;
    s.terminalSet.weight = t.terminalSetWeight;
  }
  return s;
}

InvariantSet<10, 3> invariantSet(const ScenarioConfig& c, const Quadrotor& m, int grid) {
  InvariantSetOptions o;
  o.lambdaMin = c.tube.lambdaMin;
  o.lambdaMax = c.tube.lambdaMax;
  o.kappaMin = c.tube.kappaMin;
  o.kappaMax = c.tube.kappaMax;
  o.inputBackoff = c.tube.inputBackoff;
  o.grid = grid;
  const QuadrotorBounder b(m, QuadrotorBounder::parseForm(c.tube.bounder));
  return computeInvariantSet(m, b, Vec<10>(c.task.xref), o);
}

RtiOptions tubeRtiOptions() {
  RtiOptions o;
  o.rolloutNodes = true;  // every node Q positive definite (method 8.1)
  o.meritLineSearch = true;
  o.relaxInfeasible = true;
  return o;
}

TubeControllerOptions tubeControllerOptions(const ScenarioConfig& c) {
  TubeControllerOptions o;
  o.iterations = c.tube.loop.iterations;
  o.shift = c.tube.loop.shift;
  o.perInterval = static_cast<int>(std::lround(c.tube.loop.dt / c.tube.certifyStep));
  const std::string& h = c.tube.handover;
  o.handover = h == "enclose"   ? HandoverMethod::Enclose
               : h == "inherit" ? HandoverMethod::Inherit
                                : HandoverMethod::Fuse;
  if (c.tube.braking.enabled) {
    o.tail.input = c.tube.braking.input;
    o.tail.intervals = static_cast<int>(std::ceil(c.tube.braking.horizon / c.tube.loop.dt - 1e-9));
    o.tail.bounds.lambdaMin = c.tube.lambdaMin;
    o.tail.bounds.lambdaMax = c.tube.lambdaMax;
    o.tail.bounds.kappaMin = c.tube.kappaMin;
    o.tail.bounds.kappaMax = c.tube.kappaMax;
  }
  return o;
}

RtiOptions ceRtiOptions() {
  RtiOptions o;
  o.relaxInfeasible = true;
  return o;
}

}  // namespace tubempc
