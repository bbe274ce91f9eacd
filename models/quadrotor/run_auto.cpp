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

}  // namespace tubempc
