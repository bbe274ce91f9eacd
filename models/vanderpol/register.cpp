// The forced Van der Pol oscillator (vanderpol.hpp) as a registered model: its [model] keys,
// its default scenario (models/vanderpol/scenario.toml spells it out), names and units, and
// the commands with the automatic bounder.
#include "tubempc/compose/model_checks.hpp"
#include "tubempc/compose/model_commands.hpp"
#include "tubempc/compose/model_info.hpp"
#include "vanderpol/vanderpol.hpp"

namespace tubempc {

namespace {

using namespace keys;
using P = VanDerPolParams;

// 1. The parameters: one [model] key each.
std::vector<Key> vanderpolKeys() {
  return {
      {.name = "mu",
       .field = modelParam<&P::mu>,
       .range = within(-100, 100),
       .unit = "",
       .doc = "nonlinear damping `mu` of `x2' = mu (1 - x1^2) x2 - x1 + u`"},
      {.name = "u_max",
       .field = modelParam<&P::uMax>,
       .range = gt(0),
       .unit = "",
       .doc = "input box `abs(u) <= u_max`"},
      {.name = "v_max",
       .field = modelParam<&P::vMax>,
       .range = gt(0),
       .unit = "",
       .doc = "state constraint `abs(x2) <= v_max`"},
      {.name = "w_1",
       .field = modelParam<&P::w1>,
       .range = gt(0),
       .unit = "",
       .doc = "semi-axis of `W` on `x1'`",
       .scalesW = Key::WScale::HalfWidth},
      {.name = "w_2",
       .field = modelParam<&P::w2>,
       .range = gt(0),
       .unit = "",
       .doc = "semi-axis of `W` on `x2'`",
       .scalesW = Key::WScale::HalfWidth},
  };
}

// 2. The default scenario: from (1.5, 0) on the limit cycle's side to the (unstable) origin,
// with the speed limit |x2| <= 1 that a fast return rides.
ScenarioConfig vanderpolDefaults() {
  ScenarioConfig c;
  c.scenario = "vanderpol";
  c.model.name = "vanderpol";
  c.model.params = P{};
  c.task.x0 = (VecX(2) << 1.5, 0.0).finished();
  c.task.xref = VecX::Zero(2);
  c.task.Pdiag = (VecX(2) << 10.0, 1.0).finished();
  setDiscretisation(c, {.N = 15, .steps = 2, .dt = 0.1, .Rdiag = VecX::Constant(1, 1e-2)});
  // Above the multipliers: the nominal CE plan keeps |x2| <= v_max (the default 10 cut 0.035
  // into it), so CE crosses only by the disturbance.
  c.ce.softWeight = 1e4;
  // The hand-over delay is also `tubempc realtime`'s latency bound: above the latency on
  // a busy machine too (docs/realtime.md, "Other models").
  c.tube.loop.delay = 0.02;
  // (10) between RK4 nodes at the x2 limit: 0.005 left 20 of 1200 samples falling back with
  // the 0.05 delay (68 under adversarial ones with a 0.01 delay); 0.02 none.
  c.tube.stateBackoff = 0.02;
  c.tube.braking.enabled = false;
  c.tube.braking.input = VecX::Zero(1);
  c.tube.terminalSet = TerminalSetUse::Backup;
  c.tube.terminalSetRadiusScale = VecX::Ones(2);
  c.sim.duration = 6.0;
  c.sim.finePeriod = 1e-3;
  c.sim.maxHold = 5e-3;
  return c;
}

// 3. Names and units for the outputs.
ModelInfo vanderpolInfo(const ScenarioConfig& c) {
  const VanDerPol m(modelParams<P>(c.model));
  return makeModelInfo(m, {{"x1", "-"}, {"x2", "1/s"}}, {{"u", "1/s²"}}, "s", {0, 1});
}

// 4. The model's own checks.
void vanderpolCheck(const ScenarioConfig& c, const std::string& source) {
  checkTaskEquilibrium(VanDerPol(modelParams<P>(c.model)), c, source);
}

}  // namespace

// 5. The entry.
const ModelEntry& modelEntry_vanderpol() {
  static const ModelEntry e =
      autoEntry<VanDerPol, P>({.name = "vanderpol",
                               .summary = "a forced Van der Pol oscillator: 2 states, 1 input, 2 "
                                          "disturbances; abs(x2) <= v_max",
                               .keys = vanderpolKeys,
                               .defaults = vanderpolDefaults,
                               .info = vanderpolInfo,
                               .check = vanderpolCheck});
  return e;
}

}  // namespace tubempc
