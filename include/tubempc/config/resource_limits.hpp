// Upper limits of the keys that size memory or loops (docs/config.md, "valid range"), and the
// memory estimate of a run that is checked before anything is allocated. The limits keep every
// size product inside `int`, every loop finite and every allocation below a few GB, so that bad
// input ends with an InvalidInput naming its key instead of std::bad_alloc or a hang.
#pragma once
#include <string>
#include <vector>

#include "tubempc/config/scenario.hpp"

namespace tubempc::limits {

inline constexpr int kMaxN = 1000;                     ///< ce.N, tube.N
inline constexpr int kMaxSteps = 1000;                 ///< ce.steps, tube.steps
inline constexpr int kMaxIterations = 16;              ///< ce.iterations, tube.iterations
inline constexpr int kMaxPerInterval = 1000000;        ///< tube.dt / tube.certify_step
inline constexpr int kMaxPoints = 10000;               ///< tube.braking.points
inline constexpr double kMaxHorizon = 100.0;           ///< tube.braking.horizon [s]
inline constexpr double kMaxFineSteps = 1e8;           ///< sim.duration / sim.fine_period
inline constexpr int kMaxRuns = 1000000;               ///< sim.runs (and --runs)
inline constexpr int kMaxJobs = 256;                   ///< --jobs
inline constexpr int kMaxShards = 1000000;             ///< --shard I/N: N
inline constexpr double kMaxMemoryBytes = 4e9;         ///< estimated peak memory of one command
inline constexpr long long kMaxConfigBytes = 1 << 20;  ///< size of a scenario file

}  // namespace tubempc::limits

namespace tubempc {

/// One part of the memory estimate: what it holds and the key that sizes it most (the key
/// whose value is farthest beyond its default in the direction that costs memory).
struct MemoryPart {
  std::string key;
  std::string what;
  double bytes = 0;
};

/// How `tubempc run` executes a scenario (the fields of ScenarioRunOptions that cost memory).
struct MemoryShape {
  int jobs = 1;                 ///< worker threads
  bool ce = true, tube = true;  ///< controllers that run (and-ed with the config's enabled)
  int recordRuns = 50;          ///< disturbed runs whose trajectories are kept
  double recordEvery = 0.01;    ///< [s] between recorded rows
};

/// The estimated peak memory of running `c` with `shape`, by part: the Monte Carlo results,
/// the recorded trajectories and tubes, the publication buffers and the OCP solvers. An upper
/// estimate (vector growth included), meant to within a factor of two.
std::vector<MemoryPart> estimateMemory(const ScenarioConfig& c, const MemoryShape& shape);

/// Throws InvalidInput "<source>: <key>: ..." naming the key of the largest part when the
/// estimate exceeds limits::kMaxMemoryBytes.
void checkMemory(const ScenarioConfig& c, const MemoryShape& shape, const std::string& source);

}  // namespace tubempc
