// The model-free entry points (compose/dispatch.hpp): the model's entry and its bounder do the
// work.
#include "tubempc/compose/dispatch.hpp"

#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/core/error.hpp"
#include "tubempc/scenario/model_registry.hpp"
#include "tubempc/sim/invariant_report.hpp"
#include "tubempc/sim/lqr_tube_check.hpp"
#include "tubempc/sim/realtime_run.hpp"
#include "tubempc/sim/rti_bench.hpp"
#include "tubempc/validate/ocp_validation.hpp"

namespace tubempc {

namespace {
const BounderEntry& bounderOf(const ScenarioConfig& cfg) {
  try {
    return findModel(cfg.model.name).bounder(cfg.tube.bounder);
  } catch (const InvalidInput& e) {
    throw InvalidInput(std::string("tube.bounder: ") + e.what());
  }
}
}  // namespace

ScenarioResult runScenario(const ScenarioConfig& cfg, const ScenarioRunOptions& opt) {
  return bounderOf(cfg).run(cfg, opt);
}

std::unique_ptr<ScenarioController> makeController(const ScenarioConfig& cfg,
                                                   const std::string& kind) {
  if (kind != "ce" && kind != "tube")
    throw InvalidInput("controller: the kind must be ce or tube (got '" + kind + "')");
  validateScenario(cfg, "controller");
  const bool tube = kind == "tube";
  if (tube ? !cfg.tube.enabled : !cfg.ce.enabled)
    throw InvalidInput("controller: " + kind + ".enabled is false in this scenario");
  return bounderOf(cfg).controller(cfg, tube);
}

InvariantReport scenarioInvariant(const ScenarioConfig& cfg, int grid, int starts) {
  return bounderOf(cfg).invariant(cfg, grid, starts);
}

TubeCheckReport scenarioTubeCheck(const ScenarioConfig& cfg, const LqrTubeCheck& check) {
  return bounderOf(cfg).tubeCheck(cfg, check);
}

RealtimeOutcome scenarioRealtime(const ScenarioConfig& cfg, const RealtimeRun& run) {
  return bounderOf(cfg).realtime(cfg, run);
}

RtiBenchReport scenarioBench(const ScenarioConfig& cfg, int ceRtis, int tubeRtis,
                             std::uint64_t seed) {
  const ModelEntry& e = findModel(cfg.model.name);
  const BounderEntry& b = bounderOf(cfg);
  RtiBenchReport r;
  if (e.referenceBench) e.referenceBench(ceRtis, tubeRtis, seed, r);
  b.bench(cfg, ceRtis, tubeRtis, seed, r);
  return r;
}

ValidationReport scenarioValidation(const ScenarioConfig& cfg, const ValidationOptions& o) {
  const ModelEntry& e = findModel(cfg.model.name);
  const BounderEntry& b = bounderOf(cfg);
  ValidationReport r;
  r.model = cfg.model.name;
  if (o.paper && e.referenceValidate) e.referenceValidate(o, r);
  if (o.shipped) b.validate(cfg, o, r);
  return r;
}

}  // namespace tubempc
