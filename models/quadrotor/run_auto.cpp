// The quadrotor's commands with the automatic bounder (run_auto.hpp).
#include "quadrotor/run_auto.hpp"

#include "quadrotor/instances.hpp"  // the shared CE instances
#include "tubempc/compose/model_commands.hpp"

namespace tubempc {

namespace {
// The automatic bounder with the Lemma 1 bounder's domain (|pitch|, |roll| + radius <= 1.3,
// away from tan's pole), which the tube OCP then imposes (docs/bounder.md, "Using it").
AutoBounder<Quadrotor> autoBounder(const Quadrotor& m) {
  AutoBounderOptions o;
  for (const auto& [j, lim] : QuadrotorBounder(m).domainLimits())
    o.domainLimits.push_back({j, lim});
  return AutoBounder<Quadrotor>(m, o);
}
}  // namespace

ScenarioResult runQuadrotorAuto(const Quadrotor& m, const ScenarioConfig& c,
                                const ScenarioRunOptions& o) {
  return runScenarioWith(m, autoBounder(m), c, o);
}

InvariantReport quadrotorAutoInvariant(const Quadrotor& m, const ScenarioConfig& c, int grid,
                                       int starts) {
  return invariantReport(c, m, autoBounder(m), grid, starts);
}

TubeCheckReport quadrotorAutoTubeCheck(const Quadrotor& m, const ScenarioConfig& c,
                                       const LqrTubeCheck& s) {
  return tubeCheckAt(m, autoBounder(m), c, s);
}

RealtimeOutcome quadrotorAutoRealtime(const Quadrotor& m, const ScenarioConfig& c,
                                      const RealtimeRun& r) {
  return runRealtimeWith(m, autoBounder(m), c, r);
}

void quadrotorAutoValidate(const Quadrotor& m, const ScenarioConfig& c, const ValidationOptions& o,
                           ValidationReport& out) {
  validateShipped(c, m, autoBounder(m), o, out);
}

void quadrotorAutoBench(const Quadrotor& m, const ScenarioConfig& c, int ceRtis, int tubeRtis,
                        std::uint64_t seed, RtiBenchReport& out) {
  benchShipped(c, m, autoBounder(m), ceRtis, tubeRtis, seed, out);
}

std::unique_ptr<ScenarioController> quadrotorAutoController(const Quadrotor& m,
                                                            const ScenarioConfig& c, bool tube) {
  return makeControllerWith(m, autoBounder(m), c, tube);
}

}  // namespace tubempc
