// The pendulum (pendulum.hpp) as a registered model: its [model] keys, its default scenario
// (models/pendulum/scenario.toml spells it out), names and units, and the commands with the
// automatic bounder. docs/tutorial.md walks through this file.
#include "pendulum/pendulum.hpp"
#include "tubempc/compose/model_checks.hpp"
#include "tubempc/compose/model_commands.hpp"
#include "tubempc/compose/model_info.hpp"

namespace tubempc {

namespace {

using namespace keys;
using P = PendulumParams;

// 1. The parameters: one [model] key each.
std::vector<Key> pendulumKeys() {
  return {
      {.name = "g", .field = modelParam<&P::g>, .range = gt(0), .unit = "m/s²", .doc = "gravity"},
      {.name = "length",
       .field = modelParam<&P::length>,
       .range = gt(0),
       .unit = "m",
       .doc = "length"},
      {.name = "mass", .field = modelParam<&P::mass>, .range = gt(0), .unit = "kg", .doc = "mass"},
      {.name = "damping",
       .field = modelParam<&P::damping>,
       .range = ge(0),
       .unit = "N m s",
       .doc = "viscous friction at the pivot"},
      {.name = "torque_max",
       .field = modelParam<&P::torqueMax>,
       .range = gt(0),
       .unit = "N m",
       .doc = "input box `abs(u) <= torque_max`"},
      {.name = "angle_max",
       .field = modelParam<&P::angleMax>,
       .range = within(-3.2, 3.2),
       .unit = "rad",
       .doc = "state constraint `x1 <= angle_max`"},
      {.name = "w_max",
       .field = modelParam<&P::wMax>,
       .range = gt(0),
       .unit = "rad/s²",
       .doc = "disturbance set `abs(w) <= w_max`",
       .scalesW = Key::WScale::HalfWidth},
  };
}

// 2. The default scenario: lift the pendulum from hanging to 0.9 rad, 0.2 rad below the limit.
ScenarioConfig pendulumDefaults() {
  ScenarioConfig c;
  c.scenario = "pendulum";
  c.model.name = "pendulum";
  c.model.params = P{};
  c.task.x0 = VecX::Zero(2);
  c.task.xref = (VecX(2) << 0.9, 0.0).finished();
  c.task.Pdiag = (VecX(2) << 10.0, 0.1).finished();
  setDiscretisation(c, {.N = 10, .steps = 2, .dt = 0.1, .Rdiag = VecX::Constant(1, 1e-2)});
  c.tube.loop.delay = 0.01;  // the real-time latency with room for a slow host (docs/realtime.md)
  c.tube.braking.enabled = false;
  c.tube.braking.input = VecX::Zero(1);
  c.tube.terminalSet =
      TerminalSetUse::Backup;  // its tubes reach the largest set (docs/invariant.md)
  c.tube.terminalSetRadiusScale = VecX::Ones(2);
  c.sim.duration = 3.0;
  c.sim.finePeriod = 1e-4;
  c.sim.maxHold = 2.5e-3;
  return c;
}

// 3. Names and units for the outputs.
ModelInfo pendulumInfo(const ScenarioConfig& c) {
  const Pendulum m(modelParams<P>(c.model));
  return makeModelInfo(m, {{"angle", "rad"}, {"rate", "rad/s"}}, {{"torque", "N m"}}, "s", {0, 1});
}

// 4. The model's own checks.
void pendulumCheck(const ScenarioConfig& c, const std::string& source) {
  checkTaskEquilibrium(Pendulum(modelParams<P>(c.model)), c, source);
}

}  // namespace

// 5. The entry: its name is the folder's, modelEntry_<folder>; the commands run the generic
// code with the automatic bounder (compose/model_commands.hpp).
const ModelEntry& modelEntry_pendulum() {
  static const ModelEntry e =
      autoEntry<Pendulum, P>({.name = "pendulum",
                              .summary = "a torque-driven pendulum: 2 states, 1 input; x1 <= "
                                         "angle_max (docs/tutorial.md)",
                              .keys = pendulumKeys,
                              .defaults = pendulumDefaults,
                              .info = pendulumInfo,
                              .check = pendulumCheck});
  return e;
}

}  // namespace tubempc
