// The continuous stirred-tank reactor (cstr.hpp) as a registered model
// (scenario/model_registry.hpp): its [model] keys, its default scenario (models/cstr/scenario.toml
// spells it out), names and units, and the scenario run with the automatic bounder.
#include "cstr/cstr.hpp"
#include "tubempc/compose/model_checks.hpp"
#include "tubempc/compose/model_commands.hpp"
#include "tubempc/compose/model_info.hpp"

namespace tubempc {

namespace {

using namespace keys;
using P = CstrParams;

std::vector<Key> cstrKeys() {
  const Range pos = gt(0);
  return {
      {.name = "q", .field = modelParam<&P::q>, .range = pos, .unit = "L/min", .doc = "feed flow"},
      {.name = "V", .field = modelParam<&P::V>, .range = pos, .unit = "L", .doc = "volume"},
      {.name = "CAf",
       .field = modelParam<&P::CAf>,
       .range = pos,
       .unit = "mol/L",
       .doc = "feed concentration"},
      {.name = "Tf",
       .field = modelParam<&P::Tf>,
       .range = pos,
       .unit = "K",
       .doc = "feed temperature"},
      {.name = "k0",
       .field = modelParam<&P::k0>,
       .range = pos,
       .unit = "1/min",
       .doc = "pre-exponential factor of the rate `k0 exp(-EoverR / T) C_A`"},
      {.name = "EoverR",
       .field = modelParam<&P::EoverR>,
       .range = pos,
       .unit = "K",
       .doc = "activation temperature `E/R`"},
      {.name = "dH",
       .field = modelParam<&P::dH>,
       .range = pos,
       .unit = "J/mol",
       .doc = "heat of reaction `-dH`"},
      {.name = "rho", .field = modelParam<&P::rho>, .range = pos, .unit = "g/L", .doc = "density"},
      {.name = "cp",
       .field = modelParam<&P::cp>,
       .range = pos,
       .unit = "J/(g K)",
       .doc = "heat capacity"},
      {.name = "UA",
       .field = modelParam<&P::UA>,
       .range = pos,
       .unit = "J/(min K)",
       .doc = "jacket heat transfer"},
      {.name = "Tc_lo",
       .field = modelParam<&P::TcLo>,
       .range = pos,
       .unit = "K",
       .doc = "coolant temperature, lower bound"},
      {.name = "Tc_hi",
       .field = modelParam<&P::TcHi>,
       .range = pos,
       .unit = "K",
       .doc = "coolant temperature, upper bound"},
      {.name = "T_max",
       .field = modelParam<&P::Tmax>,
       .range = gt(Cstr::kT0).because(" (the operating temperature)"),
       .unit = "K",
       .doc = "runaway limit `T <= T_max`"},
      {.name = "CA_min",
       .field = modelParam<&P::CAmin>,
       .range = ge(0),
       .unit = "mol/L",
       .doc = "conversion limit `C_A >= CA_min`"},
      {.name = "w_CA",
       .field = modelParam<&P::wCA>,
       .range = pos,
       .unit = "mol/L",
       .doc = "semi-axis of `W` on the feed concentration",
       .scalesW = Key::WScale::HalfWidth},
      {.name = "w_T",
       .field = modelParam<&P::wT>,
       .range = pos,
       .unit = "K",
       .doc = "semi-axis of `W` on the feed temperature",
       .scalesW = Key::WScale::HalfWidth},
  };
}

ScenarioConfig cstrDefaults() {
  ScenarioConfig c;
  c.scenario = "cstr";
  c.model.name = "cstr";
  c.tube.terminalSet =
      TerminalSetUse::None;  // no tube reaches its invariant set (docs/invariant.md)
  P p;
  p.Tmax = 354.0;  // the runaway limit 4 K above the target: the heat-up rides it
  c.model.params = p;
  // From a cold, unconverted start (C_A = 0.75 mol/L, T = 335 K) to the open-loop unstable
  // operating point; the heavy weight on C_A makes the heat-up overshoot towards T_max.
  c.task.x0 = (VecX(2) << 0.25, -15.0).finished();
  c.task.xref = VecX::Zero(2);
  c.task.Pdiag = (VecX(2) << 1e4, 1.0).finished();
  // dt in minutes; 4 RK4 steps, as 2 broke the tube's RK4 of Q for the gains used.
  setDiscretisation(c, {.N = 10, .steps = 4, .dt = 0.1, .Rdiag = VecX::Constant(1, 1e-3)});
  c.ce.softWeight = 1e5;     // above the multipliers: CE crosses only by the disturbance
  c.tube.loop.delay = 0.02;  // min; 0.01 let the plant leave a tube in real time (docs/realtime.md)
  c.tube.eps = 1e-6;
  c.tube.Kmax = 20.0;  // K of coolant per K and per mol/L; 200 made the RK4 of Q unstable
  c.tube.Kstep = 0.5;
  c.tube.certifyStep = 0.005;
  c.tube.inputBackoff = 0.05;      // no (7) certification failures between nodes
  c.tube.stateBackoff = 0.2;       // no (10) failures at the heat-up peak (0.1: 2.5 % fallbacks)
  c.tube.braking.enabled = false;  // the operating point is unstable: no constant-input tail
  c.tube.braking.input = VecX::Constant(1, 300.0);
  c.tube.terminalSet =
      TerminalSetUse::None;  // its tubes end larger than the set (docs/invariant.md)
  c.tube.terminalSetRadiusScale = VecX::Ones(2);
  c.sim.duration = 4.0;
  c.sim.finePeriod = 1e-3;
  c.sim.maxHold = 5e-3;
  c.sim.disturbanceHold = 0.05;
  return c;
}

ModelInfo cstrInfo(const ScenarioConfig& c) {
  const Cstr m(modelParams<P>(c.model));
  return makeModelInfo(m, {{"dC_A", "mol/L"}, {"dT", "K"}}, {{"T_c", "K"}}, "min", {0, 1});
}

void cstrCheck(const ScenarioConfig& c, const std::string& source) {
  const P& p = modelParams<P>(c.model);
  if (!(p.TcLo < p.TcHi)) fail(source, "model.Tc_lo", "must be < model.Tc_hi");
  checkTaskEquilibrium(Cstr(p), c, source);
}

}  // namespace

const ModelEntry& modelEntry_cstr() {
  static const ModelEntry e =
      autoEntry<Cstr, P>({.name = "cstr",
                          .summary = "an exothermic continuous stirred-tank reactor: 2 states, "
                                     "1 input, feed disturbances; T <= T_max, C_A >= CA_min",
                          .keys = cstrKeys,
                          .defaults = cstrDefaults,
                          .info = cstrInfo,
                          .check = cstrCheck});
  return e;
}

}  // namespace tubempc
