// Upper limits of the keys that size memory or loops (docs/config.md, "valid range"). They keep
// every size product inside `int`, every loop finite and every allocation below a few GB (with
// the memory estimate of sim/memory_estimate.hpp), so that bad input ends with an InvalidInput
// naming its key instead of std::bad_alloc or a hang.
#pragma once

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
