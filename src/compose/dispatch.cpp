// runScenario and makeController (compose/dispatch.hpp): the model's entry does the work.
#include "tubempc/compose/dispatch.hpp"

#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/core/error.hpp"
#include "tubempc/scenario/model_registry.hpp"

namespace tubempc {

ScenarioResult runScenario(const ScenarioConfig& cfg, const ScenarioRunOptions& opt) {
  return findModel(cfg.model.name).run(cfg, opt);
}

std::unique_ptr<ScenarioController> makeController(const ScenarioConfig& cfg,
                                                   const std::string& kind) {
  if (kind != "ce" && kind != "tube")
    throw InvalidInput("controller: the kind must be ce or tube (got '" + kind + "')");
  validateScenario(cfg, "controller");
  const bool tube = kind == "tube";
  if (tube ? !cfg.tube.enabled : !cfg.ce.enabled)
    throw InvalidInput("controller: " + kind + ".enabled is false in this scenario");
  return findModel(cfg.model.name).controller(cfg, tube);
}

}  // namespace tubempc
