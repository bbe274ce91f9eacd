// The planar VTOL aircraft (pvtol.hpp) as a registered model: its [model] keys, its default
// scenario (models/pvtol/scenario.toml spells it out), names and units, and the commands with
// the automatic bounder, which covers its state-dependent input gain G(x) (method section 11).
#include "pvtol/pvtol.hpp"
#include "tubempc/compose/model_checks.hpp"
#include "tubempc/compose/model_commands.hpp"
#include "tubempc/compose/model_info.hpp"

namespace tubempc {

namespace {

using namespace keys;
using P = PvtolParams;

// 1. The parameters: one [model] key each.
std::vector<Key> pvtolKeys() {
  return {
      {.name = "g", .field = modelParam<&P::g>, .range = gt(0), .unit = "m/s²", .doc = "gravity"},
      {.name = "eps",
       .field = modelParam<&P::eps>,
       .range = within(-1, 1),
       .unit = "m",
       .doc = "coupling of the rolling moment into the translation"},
      {.name = "drag",
       .field = modelParam<&P::drag>,
       .range = ge(0),
       .unit = "1/s",
       .doc = "linear drag on both velocities"},
      {.name = "thrust_min",
       .field = modelParam<&P::thrustMin>,
       .range = ge(0),
       .unit = "m/s²",
       .doc = "input box `u1 >= thrust_min` (below g)"},
      {.name = "thrust_max",
       .field = modelParam<&P::thrustMax>,
       .range = gt(0),
       .unit = "m/s²",
       .doc = "input box `u1 <= thrust_max` (above g)"},
      {.name = "moment_max",
       .field = modelParam<&P::momentMax>,
       .range = gt(0),
       .unit = "rad/s²",
       .doc = "input box `abs(u2) <= moment_max`"},
      {.name = "wall",
       .field = modelParam<&P::wall>,
       .range = within(-100, 100),
       .unit = "m",
       .doc = "state constraint `x1 <= wall`"},
      {.name = "w_1",
       .field = modelParam<&P::w1>,
       .range = gt(0),
       .unit = "m/s²",
       .doc = "semi-axis of `W` on the horizontal acceleration",
       .scalesW = Key::WScale::HalfWidth},
      {.name = "w_2",
       .field = modelParam<&P::w2>,
       .range = gt(0),
       .unit = "m/s²",
       .doc = "semi-axis of `W` on the vertical acceleration",
       .scalesW = Key::WScale::HalfWidth},
  };
}

// 2. The default scenario: from hover a side step of 3 m to 0.1 m short of the wall, the
// velocities weighted lightly: an approach whose overshoot the certainty-equivalent plan lets
// ride the wall. With the velocities unweighted (the quadrotor's P) the approach tilts past
// 0.5 rad and the tube grows too wide to certify (docs/models.md).
ScenarioConfig pvtolDefaults() {
  ScenarioConfig c;
  c.scenario = "pvtol";
  c.model.name = "pvtol";
  c.model.params = P{};
  c.task.x0 = (VecX(6) << 0.0, 1.0, 0, 0, 0, 0).finished();
  c.task.xref = (VecX(6) << 3.0, 1.0, 0, 0, 0, 0).finished();
  c.task.Pdiag = (VecX(6) << 1.0, 1.0, 0, 0.1, 0.1, 0).finished();
  setDiscretisation(c, {.N = 10, .steps = 2, .dt = 0.1, .Rdiag = VecX::Constant(2, 1e-2)});
  // One RTI per sample and a 2 ms certification grid (the tube's time constants are 0.1 s and
  // more) keep the high level's latency well inside the 80 ms hand-over delay; the
  // dual-number tube Jacobian and the G(x) bounder make it that slow (docs/models.md).
  c.tube.loop.iterations = 1;
  c.tube.certifyStep = 2e-3;
  c.tube.loop.delay = 0.08;
  // (10) between the RK4 nodes on the approach to the wall: 0.005 left 4 of 60 samples per
  // run falling back (the one-iteration RTI's plan, re-integrated, crosses it), 0.02 two.
  c.tube.stateBackoff = 0.02;
  c.tube.braking.enabled = false;
  c.tube.braking.input = (VecX(2) << 9.81, 0.0).finished();
  // The invariant set exists (`tubempc invariant`) but the tubes' ends never lie inside it
  // 0.1 m from the wall: the certified backup tail is the backup.
  c.tube.terminalSet = TerminalSetUse::None;
  c.tube.terminalSetRadiusScale = VecX::Ones(6);
  c.sim.duration = 6.0;
  c.sim.finePeriod = 5e-4;
  c.sim.maxHold = 2.5e-3;
  return c;
}

// 3. Names and units for the outputs.
ModelInfo pvtolInfo(const ScenarioConfig& c) {
  const Pvtol m(modelParams<P>(c.model));
  return makeModelInfo(m,
                       {{"x", "m"},
                        {"height", "m"},
                        {"roll", "rad"},
                        {"vx", "m/s"},
                        {"vy", "m/s"},
                        {"roll rate", "rad/s"}},
                       {{"thrust", "m/s²"}, {"moment", "rad/s²"}}, "s", {0, 1});
}

// 4. The model's own checks.
void pvtolCheck(const ScenarioConfig& c, const std::string& source) {
  checkTaskEquilibrium(Pvtol(modelParams<P>(c.model)), c, source);
}

}  // namespace

// 5. The entry.
const ModelEntry& modelEntry_pvtol() {
  static const ModelEntry e =
      autoEntry<Pvtol, P>({.name = "pvtol",
                           .summary = "a planar VTOL aircraft with the state-dependent input "
                                      "gain G(x): 6 states, 2 inputs, 2 disturbances; x1 <= wall",
                           .keys = pvtolKeys,
                           .defaults = pvtolDefaults,
                           .info = pvtolInfo,
                           .check = pvtolCheck});
  return e;
}

}  // namespace tubempc
