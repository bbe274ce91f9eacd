// The quadrotor's commands with the automatic bounder (tube.bounder = "auto"), compiled apart
// from the Lemma 1 ones: each is a full instance of the tube controller.
#pragma once
#include "quadrotor/quadrotor.hpp"
#include "tubempc/scenario/scenario.hpp"
#include "tubempc/sim/invariant_report.hpp"
#include "tubempc/sim/lqr_tube_check.hpp"
#include "tubempc/sim/realtime_run.hpp"
#include "tubempc/sim/rti_bench.hpp"
#include "tubempc/sim/scenario_controller.hpp"
#include "tubempc/sim/scenario_run.hpp"
#include "tubempc/validate/ocp_validation.hpp"

namespace tubempc {

ScenarioResult runQuadrotorAuto(const Quadrotor& m, const ScenarioConfig& c,
                                const ScenarioRunOptions& o);
InvariantReport quadrotorAutoInvariant(const Quadrotor& m, const ScenarioConfig& c, int grid,
                                       int starts);
TubeCheckReport quadrotorAutoTubeCheck(const Quadrotor& m, const ScenarioConfig& c,
                                       const LqrTubeCheck& s);
RealtimeOutcome quadrotorAutoRealtime(const Quadrotor& m, const ScenarioConfig& c,
                                      const RealtimeRun& r);
void quadrotorAutoValidate(const Quadrotor& m, const ScenarioConfig& c, const ValidationOptions& o,
                           ValidationReport& out);
std::unique_ptr<ScenarioController> quadrotorAutoController(const Quadrotor& m,
                                                            const ScenarioConfig& c, bool tube);
void quadrotorAutoBench(const Quadrotor& m, const ScenarioConfig& c, int ceRtis, int tubeRtis,
                        std::uint64_t seed, RtiBenchReport& out);

}  // namespace tubempc
