// The chemostat (chemostat.hpp) as a registered model: its [model] keys, its default scenario
// (models/chemostat/scenario.toml spells it out), names and units, and the commands with the
// automatic bounder, which covers its state-dependent input gain G(x) (method section 11).
#include "chemostat/chemostat.hpp"
#include "tubempc/compose/model_checks.hpp"
#include "tubempc/compose/model_commands.hpp"
#include "tubempc/compose/model_info.hpp"

namespace tubempc {

namespace {

using namespace keys;
using P = ChemostatParams;

// 1. The parameters: one [model] key each.
std::vector<Key> chemostatKeys() {
  return {
      {.name = "mu_max",
       .field = modelParam<&P::muMax>,
       .range = gt(0),
       .unit = "1/h",
       .doc = "maximal specific growth rate of Monod's `mu(S) = mu_max S / (K_s + S)`"},
      {.name = "K_s",
       .field = modelParam<&P::Ks>,
       .range = gt(0),
       .unit = "g/L",
       .doc = "Monod half-saturation constant"},
      {.name = "yield",
       .field = modelParam<&P::yield>,
       .range = gt(0),
       .unit = "",
       .doc = "biomass yield `Y` (g biomass per g substrate)"},
      {.name = "S_in",
       .field = modelParam<&P::sIn>,
       .range = gt(0),
       .unit = "g/L",
       .doc = "substrate concentration of the feed"},
      {.name = "D_min",
       .field = modelParam<&P::dMin>,
       .range = ge(0),
       .unit = "1/h",
       .doc = "input box `D >= D_min`"},
      {.name = "D_max",
       .field = modelParam<&P::dMax>,
       .range = gt(0),
       .unit = "1/h",
       .doc = "input box `D <= D_max` (above `D_min`)"},
      {.name = "S_max",
       .field = modelParam<&P::sMax>,
       .range = within(0, 1000),
       .unit = "g/L",
       .doc = "state constraint `x2 <= S_max` (effluent substrate limit)"},
      {.name = "w_1",
       .field = modelParam<&P::w1>,
       .range = gt(0),
       .unit = "g/(L h)",
       .doc = "semi-axis of `W` on the biomass rate (growth variation)",
       .scalesW = Key::WScale::HalfWidth},
      {.name = "w_2",
       .field = modelParam<&P::w2>,
       .range = gt(0),
       .unit = "g/(L h)",
       .doc = "semi-axis of `W` on the substrate rate (feed variation)",
       .scalesW = Key::WScale::HalfWidth},
  };
}

// 2. The default scenario: raise the dilution rate from 0.35 to 0.4 1/h, from the steady state
// (X, S) = (4.7667, 0.4667) g/L to (4.6, 0.8) g/L, with the effluent limit S <= 0.81 g/L just
// above the target, under growth and feed variations of 1.5 % of the rates (mu X = 1.84,
// D S_in = 4 g/(L h)). Time in hours. The mass balance z = S_in - S - X/Y is a mode the dilution
// rate cannot move at a steady state (it decays at the rate D only): the start tube's
// multipliers are raised until their Riccati shift stays below that rate (method section 4).
// At low dilution rates Monod's curvature makes the start need a smaller tube.eps
// (`tubempc doctor` names it).
ScenarioConfig chemostatDefaults() {
  ScenarioConfig c;
  c.scenario = "chemostat";
  c.model.name = "chemostat";
  c.model.params = P{};  // S_max = 0.81 g/L, w = (0.03, 0.06) g/(L h): chemostat.hpp
  c.task.x0 = (VecX(2) << 4.766666666667, 0.466666666667).finished();  // D = 0.35
  c.task.xref = (VecX(2) << 4.6, 0.8).finished();                      // D = 0.4
  c.task.Pdiag = (VecX(2) << 10.0, 1.0).finished();
  setDiscretisation(c, {.N = 10, .steps = 2, .dt = 0.1, .Rdiag = VecX::Constant(1, 1e-2)});
  c.ce.softWeight = 1e4;  // above the constraint multipliers (docs/tutorial.md, step 2)
  // One RTI per sample (the G(x) path, docs/troubleshooting.md); the hand-over delay 0.04 h is
  // the latency bound of `tubempc realtime`, where an hour runs as a second: 40 ms, above the
  // doctor's p99 (17 to 36 ms on 2 busy cores).
  c.tube.loop.iterations = 1;
  c.tube.loop.delay = 0.04;
  c.tube.eps = 3e-3;
  // (10) kept 0.01 g/L inside the limit at the nodes: with the pendulum's 0.005 the tube between
  // the nodes crossed it near the target and one run in 200 fell back until its tubes expired.
  c.tube.stateBackoff = 0.01;
  c.tube.braking.enabled = false;
  c.tube.braking.input = VecX::Constant(1, 0.4);
  // No robust invariant set fits the 0.01 g/L between the target and the limit at this W
  // (`tubempc invariant`: every LMI infeasible): the tubes stop short of the target instead.
  c.tube.terminalSet = TerminalSetUse::None;
  c.tube.terminalSetRadiusScale = VecX::Ones(2);
  c.sim.duration = 3.0;
  c.sim.finePeriod = 1e-3;
  c.sim.maxHold = 5e-3;
  c.sim.disturbanceHold = 0.25;  // growth and feed drift over a quarter of an hour
  return c;
}

// 3. Names and units for the outputs.
ModelInfo chemostatInfo(const ScenarioConfig& c) {
  const Chemostat m(modelParams<P>(c.model));
  return makeModelInfo(m, {{"biomass", "g/L"}, {"substrate", "g/L"}}, {{"dilution", "1/h"}}, "h",
                       {0, 1});
}

// 4. The model's own checks.
void chemostatCheck(const ScenarioConfig& c, const std::string& source) {
  checkTaskEquilibrium(Chemostat(modelParams<P>(c.model)), c, source);
}

}  // namespace

// 5. The entry.
const ModelEntry& modelEntry_chemostat() {
  static const ModelEntry e = autoEntry<Chemostat, P>(
      {.name = "chemostat",
       .summary = "a chemostat with the dilution rate as input, the state-dependent input gain "
                  "G(x): 2 states, 1 input, 2 disturbances; x2 <= S_max",
       .keys = chemostatKeys,
       .defaults = chemostatDefaults,
       .info = chemostatInfo,
       .check = chemostatCheck});
  return e;
}

}  // namespace tubempc
