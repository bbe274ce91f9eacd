// runScenario: the registered model of model.name runs it (config/model_registry.hpp).
#include "tubempc/sim/scenario_run.hpp"

#include "tubempc/config/model_registry.hpp"

namespace tubempc {

ScenarioResult runScenario(const ScenarioConfig& cfg, const ScenarioRunOptions& opt) {
  return findModel(cfg.model.name).run(cfg, opt);
}

}  // namespace tubempc
