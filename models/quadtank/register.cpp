// Johansson's quadruple tank (quadtank.hpp) as a registered model (scenario/model_registry.hpp):
// its [model] keys, its default scenario (models/quadtank/scenario.toml spells it out), names
// and units, and the scenario run with the automatic bounder.
#include "quadtank/quadtank.hpp"
#include "tubempc/compose/model_checks.hpp"
#include "tubempc/compose/model_commands.hpp"
#include "tubempc/compose/model_info.hpp"

namespace tubempc {

namespace {

using namespace keys;
using P = QuadTankParams;

std::vector<Key> quadtankKeys() {
  const Range pos = gt(0);
  return {
      {.name = "A",
       .field = modelParam<&P::A>,
       .entries = 4,
       .range = pos,
       .unit = "cm²",
       .doc = "tank cross-sections (lower 1, 2; upper 3, 4)"},
      {.name = "a",
       .field = modelParam<&P::a>,
       .entries = 4,
       .range = pos,
       .unit = "cm²",
       .doc = "outlet cross-sections"},
      {.name = "g", .field = modelParam<&P::g>, .range = pos, .unit = "cm/s²", .doc = "gravity"},
      {.name = "k1",
       .field = modelParam<&P::k1>,
       .range = pos,
       .unit = "cm³/(V s)",
       .doc = "pump 1 gain"},
      {.name = "k2",
       .field = modelParam<&P::k2>,
       .range = pos,
       .unit = "cm³/(V s)",
       .doc = "pump 2 gain"},
      {.name = "gamma1",
       .field = modelParam<&P::gamma1>,
       .range = gt(0).lt(1),
       .doc = "valve split of pump 1 to lower tank 1 (the rest to upper tank 4)"},
      {.name = "gamma2",
       .field = modelParam<&P::gamma2>,
       .range = gt(0).lt(1),
       .doc = "valve split of pump 2 to lower tank 2 (the rest to upper tank 3)"},
      {.name = "u_max",
       .field = modelParam<&P::uMax>,
       .range = pos,
       .unit = "V",
       .doc = "pump voltages in `[0, u_max]`"},
      {.name = "h_max",
       .field = modelParam<&P::hMax>,
       .range = pos,
       .unit = "cm",
       .doc = "every level `<= h_max`"},
      {.name = "h_min",
       .field = modelParam<&P::hMin>,
       .range = pos,
       .unit = "cm",
       .doc = "every level `>= h_min`",
       .also = "< `model.h_max`"},
      {.name = "w_flow",
       .field = modelParam<&P::wFlow>,
       .range = pos,
       .unit = "cm³/s",
       .doc = "semi-axis of `W` on each lower tank's unmeasured flow",
       .scalesW = Key::WScale::HalfWidth},
  };
}

ScenarioConfig quadtankDefaults() {
  ScenarioConfig c;
  c.scenario = "quadtank";
  c.model.name = "quadtank";
  c.tube.terminalSet =
      TerminalSetUse::None;  // no tube reaches its invariant set (docs/invariant.md)
  P p;
  p.hMax = 12.13;  // the overflow limit 0.13 cm above the target: the rise rides it
  c.model.params = p;
  // Raise the lower levels from 8 cm to 12 cm (steady states, the upper levels with them).
  const QuadTank m(p);
  Vec<4> x0, xref;
  Vec<2> u;
  m.equilibrium(8.0, 8.0, x0, u);
  m.equilibrium(12.0, 12.0, xref, u);
  c.task.x0 = x0;
  c.task.xref = xref;
  c.task.Pdiag = (VecX(4) << 1.0, 1.0, 0.0, 0.0).finished();
  // dt in seconds; 10 s x 2 RK4 steps left most tube RTIs failing.
  setDiscretisation(c, {.N = 8, .steps = 3, .dt = 5.0, .Rdiag = VecX::Constant(2, 1e-2)});
  // 5 fine periods, far above the latency: the fast loop swaps tubes up to one fine period
  // late, and a delay of one fine period let the plant leave its tube (docs/realtime.md).
  c.tube.loop.delay = 0.25;
  c.tube.eps = 1e-4;
  c.tube.lambdaMax = 1e4;  // time constants of minutes (docs/models.md)
  c.tube.kappaMax = 1e5;
  c.tube.Kmax = 20.0;
  c.tube.Kstep = 0.5;
  c.tube.certifyStep = 0.5;
  c.tube.inputBackoff = 0.06;
  c.tube.stateBackoff = 0.03;
  c.tube.braking.enabled = false;
  c.tube.braking.input = u;
  // The invariant set's radius as a fraction of each level: the upper tanks are near empty,
  // where the square-root outflow's bound grows without limit.
  c.tube.terminalSet =
      TerminalSetUse::None;  // no invariant set below the overflow limit (docs/invariant.md)
  c.tube.terminalSetRadius = 0.6;
  c.tube.terminalSetRadiusScale = xref;
  c.sim.duration = 400.0;
  c.sim.finePeriod = 0.05;
  c.sim.maxHold = 0.25;
  c.sim.disturbanceHold = 50.0;  // a slowly drifting unmeasured flow
  return c;
}

ModelInfo quadtankInfo(const ScenarioConfig& c) {
  const QuadTank m(modelParams<P>(c.model));
  return makeModelInfo(m, {{"h1", "cm"}, {"h2", "cm"}, {"h3", "cm"}, {"h4", "cm"}},
                       {{"pump 1", "V"}, {"pump 2", "V"}}, "s", {0, 1});
}

void quadtankCheck(const ScenarioConfig& c, const std::string& source) {
  const P& p = modelParams<P>(c.model);
  if (!(p.hMin < p.hMax)) fail(source, "model.h_min", "must be < model.h_max");
  checkTaskEquilibrium(QuadTank(p), c, source);
}

}  // namespace

const ModelEntry& modelEntry_quadtank() {
  static const ModelEntry e =
      autoEntry<QuadTank, P>({.name = "quadtank",
                              .summary = "Johansson's quadruple tank: 4 levels, 2 pumps, "
                                         "unmeasured flows; every level in [h_min, h_max]",
                              .keys = quadtankKeys,
                              .defaults = quadtankDefaults,
                              .info = quadtankInfo,
                              .check = quadtankCheck});
  return e;
}

}  // namespace tubempc
