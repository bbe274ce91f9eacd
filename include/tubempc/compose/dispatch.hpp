#pragma once
// The model-free entry points: the registered model named by model.name runs the scenario or
// builds its controller (scenario/model_registry.hpp).
#include <memory>
#include <string>

#include "tubempc/scenario/scenario.hpp"
#include "tubempc/sim/scenario_controller.hpp"
#include "tubempc/sim/scenario_run.hpp"

namespace tubempc {

/// Throws InvalidInput for a config the model cannot run (unknown model, infeasible start).
ScenarioResult runScenario(const ScenarioConfig& cfg, const ScenarioRunOptions& opt);

/// The controller `kind` ("ce" or "tube") of the scenario, initialised from task.x0; the tube
/// controller's active tube is the certified start tube. Throws InvalidInput.
std::unique_ptr<ScenarioController> makeController(const ScenarioConfig& cfg,
                                                   const std::string& kind);

}  // namespace tubempc
