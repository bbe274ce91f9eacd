// The quadrotor's scenario with the automatic bounder (run_auto.hpp).
#include "quadrotor/run_auto.hpp"

#include "tubempc/sim/quadrotor_instances.hpp"  // the shared CE instances
#include "tubempc/sim/scenario_runner.hpp"
#include "tubempc/tube/auto_bounder.hpp"

namespace tubempc {

namespace {
// The automatic bounder with the Lemma 1 bounder's domain (|pitch|, |roll| + radius <= 1.3,
// away from tan's pole), which the tube OCP then imposes (docs/bounder.md, "Using it").
AutoBounder<Quadrotor> autoBounder(const Quadrotor& m) {
  AutoBounderOptions o;
  for (const auto& [j, lim] : QuadrotorBounder(m).domainLimits())
    o.domainLimits.push_back({j, lim});
  return AutoBounder<Quadrotor>(m, o);
}
}  // namespace

ScenarioResult runQuadrotorAuto(const Quadrotor& m, const ScenarioConfig& c,
                                const ScenarioRunOptions& o) {
  return runScenarioWith(m, autoBounder(m), c, o);
}

InvariantReport quadrotorAutoInvariant(const Quadrotor& m, const ScenarioConfig& c, int grid,
                                       int starts) {
  return invariantReport(c, m, autoBounder(m), grid, starts);
}

TubeCheckReport quadrotorAutoTubeCheck(const Quadrotor& m, const ScenarioConfig& c,
                                       const LqrTubeCheck& s) {
  const AutoBounder<Quadrotor> b = autoBounder(m);
  return runLqrTubeCheck(TubeDynamics<Quadrotor, AutoBounder<Quadrotor>>(m, b), Vec<10>(c.task.x0),
                         Vec<10>(c.task.xref), equilibriumInput(m, Vec<10>(c.task.xref)), s);
}

}  // namespace tubempc
