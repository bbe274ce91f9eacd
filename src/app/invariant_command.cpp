// `tubempc invariant [CONFIG]`: the robust invariant terminal set of the scenario's target
// (docs/invariant.md), checked in double precision and by simulation, for the config's model.
#include <iomanip>
#include <nlohmann/json.hpp>

#include "tubempc/app/commands.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/scenario/model_registry.hpp"
#include "tubempc/sim/invariant_report.hpp"

namespace tubempc::app {

namespace {
constexpr double kSimTol = 1e-6;  // on the extrapolated excess (docs/invariant.md)

std::vector<double> asVector(const VecX& v) { return {v.data(), v.data() + v.size()}; }
}  // namespace

nlohmann::json invariantJson(const ScenarioConfig& cfg, const InvariantReport& set) {
  if (set.status != InvariantStatus::Ok)
    return {{"error", to_string(set.status)}, {"lmis", set.lmis}, {"held", false}};
  const InvariantSimResult& sim = set.sim;
  const bool held = set.check.ok() && sim.finite && set.simHalf.finite &&
                    set.simExcess <= kSimTol && sim.inputViolations == 0 &&
                    set.simHalf.inputViolations == 0;
  const auto& c = set.check;
  nlohmann::json j{{"model", cfg.model.name},
                   {"size", cfg.tube.terminalSetSize},
                   {"bounder", cfg.tube.bounder},
                   {"trace", set.trace},
                   {"smallest_trace", set.smallestTrace},
                   {"scale", set.scale},
                   {"max_eig_phi", c.maxEigPhi},
                   {"input_margin_min", c.inputMarginMin},
                   {"state_margin_min", c.stateMarginMin},
                   {"lambda", set.lambda},
                   {"kappa", set.kappa},
                   {"radius", set.radius},
                   {"lmis", set.lmis},
                   {"verified", set.verified},
                   {"seconds", set.seconds},
                   {"sim_starts", set.simStarts},
                   {"sim_step", set.simStep},
                   {"sim_max_ratio", sim.maxRatio},
                   {"sim_max_ratio_half_step", set.simHalf.maxRatio},
                   {"sim_excess_extrapolated", set.simExcess},
                   {"sim_input_violations", sim.inputViolations},
                   {"held", held},
                   {"stored_set", set.storedSet}};
  j["x_ref"] = asVector(set.xref);
  j["u_ref"] = asVector(set.uref);
  j["Q_ref_diag"] = asVector(set.Q.diagonal());
  for (int i = 0; i < set.Q.rows(); ++i) j["Q_ref"].push_back(asVector(set.Q.row(i).transpose()));
  for (int i = 0; i < set.K.rows(); ++i) j["K_ref"].push_back(asVector(set.K.row(i).transpose()));
  return j;
}

int runInvariant(const InvariantArgs& a, std::ostream& out) {
  const ScenarioConfig cfg = a.config.empty() ? defaultScenario() : loadScenario(a.config);
  const InvariantReport set = findModel(cfg.model.name).invariant(cfg, a.grid, a.starts);
  if (set.status != InvariantStatus::Ok) {
    if (a.json)
      out << nlohmann::json{{"error", to_string(set.status)}, {"lmis", set.lmis}}.dump() << "\n";
    else
      out << "invariant set: " << to_string(set.status) << " (" << set.lmis << " LMIs)\n";
    return 1;
  }
  const nlohmann::json j = invariantJson(cfg, set);
  const bool held = j["held"].get<bool>();
  const InvariantSimResult& sim = set.sim;
  const auto& c = set.check;
  if (a.json) {
    out << j.dump() << "\n";
  } else {
    out << std::setprecision(6) << "invariant set at x_ref (" << cfg.model.name << ", bounder "
        << cfg.tube.bounder << ", " << cfg.tube.terminalSetSize << "): trace " << set.trace
        << " (smallest " << set.smallestTrace << ", Q >= " << set.scale << " Q_smallest), lambda "
        << set.lambda << ", kappa " << set.kappa << ", D " << set.radius << "\n  max eig Phi "
        << c.maxEigPhi << ", input margin " << c.inputMarginMin << ", state margin "
        << c.stateMarginMin << " (" << set.lmis << " LMIs, " << set.seconds
        << " s)\n  simulated from " << set.simStarts << " boundary points at step " << set.simStep
        << ", adversarial: max ratio " << sim.maxRatio << " (half step " << set.simHalf.maxRatio
        << ", extrapolated excess " << set.simExcess << "), input violations "
        << sim.inputViolations << "\n  " << (held ? "invariant" : "NOT INVARIANT")
        << "\n  the stored set (models/" << cfg.model.name
        << "/invariant_set.json): " << set.storedSet << "\n";
  }
  return held ? 0 : 1;
}

}  // namespace tubempc::app
