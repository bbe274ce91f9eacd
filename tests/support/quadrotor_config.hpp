// For the tests and benchmarks: the quadrotor's model and the settings of its two controllers
// with its Lemma 1 bounder of tube.bounder (the generic forms: scenario/controller_settings.hpp).
// Set-up code: allocates, throws InvalidInput (unknown model, terminal ingredients failing).
#pragma once
#include "quadrotor/quadrotor.hpp"
#include "tubempc/scenario/controller_settings.hpp"

namespace tubempc {

/// The Table I parameters of [model]; throws for a model name other than "quadrotor".
QuadrotorParams quadrotorParams(const ModelConfig& c);

/// tubeSettings with the Lemma 1 bounder of tube.bounder ("trace" for "auto").
TubeOcpSettings tubeSettings(const ScenarioConfig& c, const Quadrotor& m);

/// invariantSet with the Lemma 1 bounder of tube.bounder ("trace" for "auto").
InvariantSet<10, 3> invariantSet(const ScenarioConfig& c, const Quadrotor& m, int grid = 7);

}  // namespace tubempc
