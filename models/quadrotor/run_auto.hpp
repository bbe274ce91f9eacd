// The quadrotor's scenario with the automatic bounder (tube.bounder = "auto"), compiled apart
// from the Lemma 1 one: each is a full instance of the tube controller.
#pragma once
#include "tubempc/config/scenario.hpp"
#include "tubempc/model/quadrotor.hpp"
#include "tubempc/sim/scenario_run.hpp"

namespace tubempc {

ScenarioResult runQuadrotorAuto(const Quadrotor& m, const ScenarioConfig& c,
                                const ScenarioRunOptions& o);

}  // namespace tubempc
