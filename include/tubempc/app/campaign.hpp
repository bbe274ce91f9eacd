// A campaign as `tubempc run` computes and writes it, for the program and the Python bindings:
// run it (or one shard of it), its summary.json, and every output file.
#pragma once
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

#include "tubempc/app/partial_result.hpp"
#include "tubempc/sim/scenario_run.hpp"

namespace tubempc::app {

/// `run`'s choice of controllers on a scenario: `controller` is ce | tube | tube-zo (the tube
/// controller in the zero-order mode: sets tube.mode) | both; `jobs` worker threads, 0: one per
/// core. Checks the scenario again (validateScenario, `source` in messages) and returns the
/// options with default recording. Throws InvalidInput.
ScenarioRunOptions campaignOptions(ScenarioConfig& cfg, const std::string& controller, int jobs,
                                   const std::string& source);

/// Runs the campaign (opt.shard of opt.shards) and records what `run` reports: the outcome
/// before any file is written. `configName` names the scenario's source in the summary,
/// `controller` is --controller's value. Throws InvalidInput.
RunOutcome runCampaign(const ScenarioConfig& cfg, const ScenarioRunOptions& opt,
                       const std::string& configName, const std::string& controller);

/// The tube controller's key in the summary: "tube", or "tube_zero_order" in the zero-order
/// mode, so that its figures are never read as the full mode's.
inline const char* tubeKey(const ScenarioConfig& cfg) {
  return cfg.tube.mode == TubeMode::ZeroOrder ? "tube_zero_order" : "tube";
}

/// summary.json of a whole campaign (run or merged), without the keys the figures add
/// ("figures", "figures_note").
nlohmann::json runSummary(const ScenarioConfig& cfg, const RunOutcome& o);

/// Writes summary.json, config.toml, the CSVs, the figures (when `figures`) and report.md into
/// `dir`, staged so that a failure leaves it as it was, and prints the outcome on `out`.
/// Returns 0 when the tube controller (if it ran) held (its verdict, app/run_verdict.hpp), else 1.
int writeCampaign(const ScenarioConfig& cfg, const RunOutcome& o, const std::string& dir,
                  bool figures, std::ostream& out);

}  // namespace tubempc::app
