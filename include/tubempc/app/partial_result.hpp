// A shard's result (`tubempc run --shard I/N`) and the merge of all shards (`tubempc merge`),
// docs/run.md "Campaigns on many machines". A shard stores each controller's digest of its runs
// (sim/run_digest.hpp: exact counts and extremes, quantile sketches) and the full records of the
// recorded runs in its range, so its file does not grow with the number of runs; the merge
// folds the digests in shard order and has the unsplit run's counts and percentiles exactly.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tubempc/sim/scenario_run.hpp"

namespace tubempc::app {

/// What `run` computed, before any file is written: the whole run, one shard or a merge.
struct RunOutcome {
  std::string configToml;  ///< the scenario as run (toToml): equal in every shard
  std::string configName;  ///< the CONFIG argument, or "embedded default"
  std::string controller;  ///< --controller: ce | tube | tube-zo | both
  int runs = 0;            ///< disturbed runs of the whole campaign
  int shard = 0, shards = 1;
  int mergedShards = 0;  ///< a merge: how many shards it combined
  int recordRuns = 50;
  double recordEvery = 0.01;
  int jobs = 1;
  double elapsedS = 0;  ///< wall time; a merge: the shards' sum
  ScenarioResult result;
};

/// The shard file (partial.json): format tag, settings, the digests of the shard's runs
/// [first, last), its recorded runs and,
/// for shard 0, the nominal runs, the Fig. 3 tube and the feedback-law timing. Non-finite
/// numbers are written as the strings "inf", "-inf", "nan".
nlohmann::json partialJson(const RunOutcome& o);
/// Reads a partial.json back; throws InvalidInput naming `source` when it is not one.
RunOutcome partialFromJson(const nlohmann::json& j, const std::string& source);
/// Combines shards 0..N-1, each exactly once, of one campaign (the same scenario, controller
/// and recording) into the outcome of the unsplit run; throws InvalidInput otherwise.
RunOutcome mergePartials(std::vector<RunOutcome> parts);

}  // namespace tubempc::app
