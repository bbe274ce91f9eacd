// `tubempc invariant [CONFIG]`: the robust invariant terminal set of the scenario's target
// (docs/invariant.md), checked in double precision and by simulation, for the config's model.
#include <algorithm>
#include <iomanip>
#include <nlohmann/json.hpp>

#include "tubempc/app/commands.hpp"
#include "tubempc/compose/dispatch.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/sim/invariant_report.hpp"

namespace tubempc::app {

namespace {
constexpr double kSimTol = 1e-6;  // on the extrapolated excess (docs/invariant.md)

std::vector<double> asVector(const VecX& v) { return {v.data(), v.data() + v.size()}; }

nlohmann::json missesJson(const InvariantMisses& m) {
  nlohmann::json j = nlohmann::json::object();
  for (const InvariantMissReason& r : kInvariantMissReasons) j[r.json] = m.*r.count;
  return j;
}
}  // namespace

std::string invariantFailure(const InvariantReport& set) {
  std::string s = std::string(to_string(set.status)) + " (" + std::to_string(set.lmis) + " LMIs";
  const InvariantMisses& m = set.misses;
  const std::string counts = m.text();
  s += (counts.empty() ? "" : ": " + counts) + ")";
  if (set.status != InvariantStatus::NotFound) return s;
  // The reason most candidates failed names the key (the first that applies).
  const int most = std::max(
      {m.radiiOutsideDomain, m.infeasible, m.bounder, m.phi, m.inputMargin, m.stateMargin});
  if (most == 0) return s;
  if (most == m.stateMargin)
    s += ": the sets reach past a state constraint: a smaller tube.terminal_set_radius, or "
         "tube.terminal_set_radius_scale below 1 on the states near their limits";
  else if (most == m.radiiOutsideDomain || most == m.bounder)
    s += ": the bounder's domain is smaller than the radii: a smaller "
         "tube.terminal_set_radius (or its scale on the states it is sensitive to)";
  else if (most == m.inputMargin)
    s += ": the set's law needs more input than the box leaves at u_ref: a smaller W, or a "
         "target with more input margin";
  else
    s += ": no gain holds a set of these radii against W: a smaller W, or another "
         "tube.terminal_set_radius (and its scale per state)";
  return s;
}

nlohmann::json invariantJson(const ScenarioConfig& cfg, const InvariantReport& set) {
  if (set.status != InvariantStatus::Ok)
    return {{"error", to_string(set.status)},
            {"message", invariantFailure(set)},
            {"lmis", set.lmis},
            {"misses", missesJson(set.misses)},
            {"held", false}};
  const InvariantSimResult& sim = set.sim;
  const bool held = set.check.ok() && sim.finite && set.simHalf.finite &&
                    set.simExcess <= kSimTol && sim.inputViolations == 0 &&
                    set.simHalf.inputViolations == 0;
  const auto& c = set.check;
  nlohmann::json j{{"model", cfg.model.name},
                   {"size", choiceName(cfg.tube.terminalSetSize)},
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
  const InvariantReport set = scenarioInvariant(cfg, a.grid, a.starts);
  if (set.status != InvariantStatus::Ok) {
    if (a.json)
      out << invariantJson(cfg, set).dump() << "\n";
    else
      out << "invariant set: " << invariantFailure(set) << "\n";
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
        << cfg.tube.bounder << ", " << choiceName(cfg.tube.terminalSetSize) << "): trace "
        << set.trace << " (smallest " << set.smallestTrace << ", Q >= " << set.scale
        << " Q_smallest), lambda " << set.lambda << ", kappa " << set.kappa << ", D " << set.radius
        << "\n  max eig Phi " << c.maxEigPhi << ", input margin " << c.inputMarginMin
        << ", state margin " << c.stateMarginMin << " (" << set.lmis << " LMIs, " << set.seconds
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
