#pragma once
// The model-free entry points: the registered model named by model.name, with its bounder named
// by tube.bounder, runs each command (scenario/model_registry.hpp). They take a validated
// scenario (compose/load_scenario.hpp) and throw InvalidInput for one the model cannot run.
#include <cstdint>
#include <memory>
#include <string>

#include "tubempc/scenario/model_registry.hpp"  // the commands' report types, declared
#include "tubempc/scenario/scenario.hpp"
#include "tubempc/sim/scenario_controller.hpp"
#include "tubempc/sim/scenario_run.hpp"

namespace tubempc {

/// The whole scenario (sim/scenario_run.hpp).
ScenarioResult runScenario(const ScenarioConfig& cfg, const ScenarioRunOptions& opt);

/// The controller `kind` ("ce" or "tube") of the scenario, initialised from task.x0; the tube
/// controller's active tube is the certified start tube. Validates the scenario first.
std::unique_ptr<ScenarioController> makeController(const ScenarioConfig& cfg,
                                                   const std::string& kind);

/// `tubempc invariant` (sim/invariant_report.hpp).
InvariantReport scenarioInvariant(const ScenarioConfig& cfg, int grid, int starts);

/// `tubempc tube-check` (sim/lqr_tube_check.hpp).
TubeCheckReport scenarioTubeCheck(const ScenarioConfig& cfg, const LqrTubeCheck& check);

/// `tubempc realtime` (sim/realtime_runner.hpp).
RealtimeOutcome scenarioRealtime(const ScenarioConfig& cfg, const RealtimeRun& run);

/// `tubempc bench`: the model's reference rows, then the configured controllers'
/// (sim/rti_bench.hpp).
RtiBenchReport scenarioBench(const ScenarioConfig& cfg, int ceRtis, int tubeRtis,
                             std::uint64_t seed);

/// `tubempc validate`: the model's reference blocks when o.paper, then the configured OCPs' when
/// o.shipped (validate/ocp_validation.hpp).
ValidationReport scenarioValidation(const ScenarioConfig& cfg, const ValidationOptions& o);

}  // namespace tubempc
