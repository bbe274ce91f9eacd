// The memory estimate of a run, checked before anything is allocated: with the key limits of
// scenario/resource_limits.hpp it turns a scenario that would exhaust memory into an
// InvalidInput naming the key that sizes it most.
#pragma once
#include <string>
#include <vector>

#include "tubempc/scenario/resource_limits.hpp"
#include "tubempc/scenario/scenario.hpp"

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
