// The quadrotor's scenario with the automatic bounder (run_auto.hpp).
#include "quadrotor/run_auto.hpp"

#include "tubempc/sim/quadrotor_instances.hpp"  // the shared CE instances
#include "tubempc/sim/scenario_runner.hpp"
#include "tubempc/tube/auto_bounder.hpp"

namespace tubempc {

ScenarioResult runQuadrotorAuto(const Quadrotor& m, const ScenarioConfig& c,
                                const ScenarioRunOptions& o) {
  return runScenarioWith(m, AutoBounder<Quadrotor>(m), c, o);
}

InvariantReport quadrotorAutoInvariant(const Quadrotor& m, const ScenarioConfig& c, int grid,
                                       int starts) {
  return invariantReport(c, m, AutoBounder<Quadrotor>(m), grid, starts);
}

TubeCheckReport quadrotorAutoTubeCheck(const Quadrotor& m, const ScenarioConfig& c,
                                       const LqrTubeCheck& s) {
  const AutoBounder<Quadrotor> b(m);
  return runLqrTubeCheck(TubeDynamics<Quadrotor, AutoBounder<Quadrotor>>(m, b),
                         Vec<10>(c.task.x0), Vec<10>(c.task.xref),
                         equilibriumInput(m, Vec<10>(c.task.xref)), s);
}

}  // namespace tubempc
