// A whole scenario: the model and both controllers built from a ScenarioConfig, a nominal
// (undisturbed) closed loop and `runs` disturbed ones per controller, on `jobs` threads.
// Run r of both controllers sees the same disturbance realisation (seed + r).
#pragma once
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "tubempc/config/scenario.hpp"
#include "tubempc/core/stats.hpp"
#include "tubempc/sim/closed_loop.hpp"

namespace tubempc {

struct ScenarioRunOptions {
  int jobs = 1;
  bool ce = true, tube = true;  ///< which controllers (and-ed with the config's enabled)
  int recordRuns = 50;          ///< disturbed runs whose trajectories are kept
  double recordEvery = 0.01;    ///< [s]
  /// A campaign split over machines (`tubempc run --shard I/N`, docs/run.md): this process runs
  /// shard `shard` of `shards`, the disturbed runs shardRuns() gives (same seeds as unsplit),
  /// and shard 0 also the nominal ones. The other entries of `runs` stay default.
  int shard = 0, shards = 1;
  /// Called from worker threads after each finished run (done, total).
  std::function<void(int, int)> progress;
};

struct ControllerResult {
  bool ran = false;
  RunResult nominal;            ///< disturbance "none"
  std::vector<RunResult> runs;  ///< disturbed runs 0..runs-1
};

struct ScenarioResult {
  ControllerResult ce, tube;
  std::vector<TubeRow> initialTube;  ///< the initial suboptimal tube from x0 (Fig. 3)
  Percentiles muNs;                  ///< one low-level evaluation (interpolation + mu) [ns]
};

/// The disturbed runs [first, second) of shard `shard` of `shards`: contiguous blocks whose
/// sizes differ by at most one, in shard order.
inline std::pair<int, int> shardRuns(int runs, int shard, int shards) {
  const auto at = [&](int i) {
    return static_cast<int>(static_cast<long long>(runs) * i / shards);
  };
  return {at(shard), at(shard + 1)};
}

/// Throws InvalidInput for a config the model cannot run (unknown model, infeasible start).
ScenarioResult runScenario(const ScenarioConfig& cfg, const ScenarioRunOptions& opt);

}  // namespace tubempc
