// A whole scenario: the model and both controllers built from a ScenarioConfig, a nominal
// (undisturbed) closed loop and `runs` disturbed ones per controller, on `jobs` threads.
// Run r of both controllers sees the same disturbance realisation (seed + r).
#pragma once
#include <algorithm>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "tubempc/core/stats.hpp"
#include "tubempc/scenario/scenario.hpp"
#include "tubempc/sim/closed_loop.hpp"
#include "tubempc/sim/run_digest.hpp"

namespace tubempc {

struct ScenarioRunOptions {
  int jobs = 1;
  bool ce = true, tube = true;  ///< which controllers (and-ed with the config's enabled)
  int recordRuns = 50;          ///< disturbed runs whose full records are kept
  double recordEvery = 0.01;    ///< [s]
  /// A campaign split over machines (`tubempc run --shard I/N`, docs/run.md): this process runs
  /// shard `shard` of `shards`, the disturbed runs shardRuns() gives (same seeds as unsplit),
  /// and shard 0 also the nominal ones. The other entries of `runs` stay default.
  int shard = 0, shards = 1;
  /// Called from worker threads after each finished run (done, total).
  std::function<void(int, int)> progress;
};

/// One controller's campaign, in memory independent of the number of runs (docs/run.md,
/// "Campaigns in bounded memory").
struct ControllerResult {
  bool ran = false;
  RunResult nominal;  ///< disturbance "none"
  /// The recorded runs, full records with trajectories: runs 0..min(recordRuns, runs)-1 (of a
  /// shard: those in its range; the others stay default). Runs are independent draws (seed +
  /// r + 1), so these are a sample of the campaign seeded by sim.seed.
  std::vector<RunResult> recorded;
  RunDigest digest;  ///< every disturbed run (of a shard: its range), folded in run order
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

/// How many disturbed runs keep their full record: runs 0..recordedRuns()-1.
inline int recordedRuns(int runs, int recordRuns) {
  return std::min(std::max(0, recordRuns), runs);
}

}  // namespace tubempc
