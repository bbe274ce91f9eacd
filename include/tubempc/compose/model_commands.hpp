// The commands of a model's entry (scenario/model_registry.hpp) over the generic code, so that an
// entry names its model once: AutoCommands<M, P> builds the model M from its parameters P
// (ScenarioConfig::model.params) and runs each command with the automatic bounder.
#pragma once
#include "tubempc/scenario/model_registry.hpp"
#include "tubempc/sim/invariant_report.hpp"
#include "tubempc/sim/lqr_tube_check.hpp"
#include "tubempc/sim/realtime_runner.hpp"
#include "tubempc/sim/rti_bench.hpp"
#include "tubempc/sim/scenario_controller_with.hpp"
#include "tubempc/sim/scenario_runner.hpp"
#include "tubempc/tube/auto_bounder.hpp"
#include "tubempc/validate/ocp_validation.hpp"

namespace tubempc {

/// `tubempc tube-check` of a configured model and bounder: the heuristic tube along the
/// clipped LQR path from task.x0 to task.xref (sim/lqr_tube_check.hpp).
template <InputAffineModel M, class Bounder>
TubeCheckReport tubeCheckAt(const M& m, const Bounder& b, const ScenarioConfig& c,
                            const LqrTubeCheck& s) {
  const Vec<M::nx> xref(c.task.xref);
  return runLqrTubeCheck(TubeDynamics<M, Bounder>(m, b), Vec<M::nx>(c.task.x0), xref,
                         equilibriumInput(m, xref), s);
}

template <InputAffineModel M, class P>
struct AutoCommands {
  static ScenarioResult run(const ScenarioConfig& c, const ScenarioRunOptions& o) {
    const M m(modelParams<P>(c.model));
    return runScenarioWith(m, AutoBounder<M>(m), c, o);
  }
  static InvariantReport invariant(const ScenarioConfig& c, int grid, int starts) {
    const M m(modelParams<P>(c.model));
    return invariantReport(c, m, AutoBounder<M>(m), grid, starts);
  }
  static TubeCheckReport tubeCheck(const ScenarioConfig& c, const LqrTubeCheck& s) {
    const M m(modelParams<P>(c.model));
    return tubeCheckAt(m, AutoBounder<M>(m), c, s);
  }
  static RealtimeOutcome realtime(const ScenarioConfig& c, const RealtimeRun& r) {
    const M m(modelParams<P>(c.model));
    return runRealtimeWith(m, AutoBounder<M>(m), c, r);
  }
  static RtiBenchReport bench(const ScenarioConfig& c, int ceRtis, int tubeRtis,
                              std::uint64_t seed) {
    const M m(modelParams<P>(c.model));
    RtiBenchReport r;
    benchShipped(c, m, AutoBounder<M>(m), ceRtis, tubeRtis, seed, r);
    return r;
  }
  static std::unique_ptr<ScenarioController> controller(const ScenarioConfig& c, bool tube) {
    const M m(modelParams<P>(c.model));
    return makeControllerWith(m, AutoBounder<M>(m), c, tube);
  }
  static ValidationReport validate(const ScenarioConfig& c, const ValidationOptions& o) {
    const M m(modelParams<P>(c.model));
    ValidationReport r;
    r.model = c.model.name;
    if (o.shipped) validateShipped(c, m, AutoBounder<M>(m), o, r);
    return r;
  }
};

/// The entry of a model with the automatic bounder: `e` gives the name, summary, keys,
/// defaults, info and checks; the sizes and every command come from M and AutoCommands<M, P>.
template <InputAffineModel M, class P>
ModelEntry autoEntry(ModelEntry e) {
  e.nx = M::nx;
  e.nu = M::nu;
  e.nw = M::nw;
  e.run = AutoCommands<M, P>::run;
  e.invariant = AutoCommands<M, P>::invariant;
  e.tubeCheck = AutoCommands<M, P>::tubeCheck;
  e.realtime = AutoCommands<M, P>::realtime;
  e.bench = AutoCommands<M, P>::bench;
  e.controller = AutoCommands<M, P>::controller;
  e.validate = AutoCommands<M, P>::validate;
  return e;
}

}  // namespace tubempc
