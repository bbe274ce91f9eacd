// The model-independent parts of the controllers' settings.
#include "tubempc/scenario/controller_settings.hpp"

namespace tubempc {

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
  o.zeroOrder = c.tube.mode == TubeMode::ZeroOrder;
  o.zeroOrderHeuristicMultipliers = c.tube.zeroOrderMultipliers == ZeroOrderMultipliers::Heuristic;
  switch (c.tube.handover) {
    case TubeHandover::Fuse:
      o.handover = HandoverMethod::Fuse;
      break;
    case TubeHandover::Enclose:
      o.handover = HandoverMethod::Enclose;
      break;
    case TubeHandover::Inherit:
      o.handover = HandoverMethod::Inherit;
      break;
  }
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
