// The commands of a model's entry (scenario/model_registry.hpp) over the generic code, written
// once for every model and bounder: bounderEntry<M, P, make> builds the model M from its
// parameters P (ScenarioConfig::model.params) and its bounder with make(m, c), and runs each
// command with them; modelEntry fills in the sizes and the bounders, autoEntry a model whose
// one bounder is the automatic one.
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

/// Every command with the model M (parameters P) and the bounder make(m, c).
template <InputAffineModel M, class P, auto make>
struct BounderCommands {
  static ScenarioResult run(const ScenarioConfig& c, const ScenarioRunOptions& o) {
    const M m(modelParams<P>(c.model));
    return runScenarioWith(m, make(m, c), c, o);
  }
  static InvariantReport invariant(const ScenarioConfig& c, int grid, int starts) {
    const M m(modelParams<P>(c.model));
    return invariantReport(c, m, make(m, c), grid, starts);
  }
  static TubeCheckReport tubeCheck(const ScenarioConfig& c, const LqrTubeCheck& s) {
    const M m(modelParams<P>(c.model));
    return tubeCheckAt(m, make(m, c), c, s);
  }
  static RealtimeOutcome realtime(const ScenarioConfig& c, const RealtimeRun& r) {
    const M m(modelParams<P>(c.model));
    return runRealtimeWith(m, make(m, c), c, r);
  }
  static void bench(const ScenarioConfig& c, int ceRtis, int tubeRtis, std::uint64_t seed,
                    RtiBenchReport& out) {
    const M m(modelParams<P>(c.model));
    benchShipped(c, m, make(m, c), ceRtis, tubeRtis, seed, out);
  }
  static std::unique_ptr<ScenarioController> controller(const ScenarioConfig& c, bool tube) {
    const M m(modelParams<P>(c.model));
    return makeControllerWith(m, make(m, c), c, tube);
  }
  static void validate(const ScenarioConfig& c, const ValidationOptions& o, ValidationReport& out) {
    const M m(modelParams<P>(c.model));
    validateShipped(c, m, make(m, c), o, out);
  }
};

/// The bounder entry serving the tube.bounder values `names`: the model M built from P, the
/// bounder by make(const M&, const ScenarioConfig&).
template <InputAffineModel M, class P, auto make>
BounderEntry bounderEntry(std::vector<std::string_view> names) {
  using C = BounderCommands<M, P, make>;
  return {.names = std::move(names),
          .run = C::run,
          .invariant = C::invariant,
          .tubeCheck = C::tubeCheck,
          .realtime = C::realtime,
          .bench = C::bench,
          .controller = C::controller,
          .validate = C::validate};
}

/// The automatic bounder of M with its default options (tube/auto_bounder.hpp).
template <InputAffineModel M>
AutoBounder<M> automaticBounder(const M& m, const ScenarioConfig&) {
  return AutoBounder<M>(m);
}

/// The entry of the model M: `e` gives the name, summary, keys, defaults, info and checks (and
/// any reference rows); the sizes come from M, the commands from `bounders`.
template <InputAffineModel M>
ModelEntry modelEntry(ModelEntry e, std::vector<BounderEntry> bounders) {
  e.nx = M::nx;
  e.nu = M::nu;
  e.nw = M::nw;
  e.bounders = std::move(bounders);
  return e;
}

/// The entry of a model whose one bounder is the automatic one ("auto").
template <InputAffineModel M, class P>
ModelEntry autoEntry(ModelEntry e) {
  return modelEntry<M>(std::move(e), {bounderEntry<M, P, automaticBounder<M>>({"auto"})});
}

}  // namespace tubempc
