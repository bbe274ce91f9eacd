// makeController (sim/scenario_controller.hpp): the model's entry builds it.
#include "tubempc/sim/scenario_controller.hpp"

#include "tubempc/config/load_scenario.hpp"
#include "tubempc/config/model_registry.hpp"
#include "tubempc/core/error.hpp"

namespace tubempc {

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
