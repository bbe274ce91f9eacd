// `tubempc validate [CONFIG]`: our SQP iterated to convergence against Ipopt on the same
// discretised NLP (same RK4, costs, constraints), for certainty-equivalent and tube MPC from
// the task's x0 of the config's model (validate/ocp_validation.hpp), with the scenario's
// (shipped) settings; for the quadrotor also with the paper's (its entry's reference blocks: 3 RK4
// steps, no terminal ingredients). The shipped tube problem has its feedback gains frozen
// (docs/solver.md says why).
#include <iomanip>
#include <nlohmann/json.hpp>

#include "tubempc/app/commands.hpp"
#include "tubempc/compose/dispatch.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/validate/ocp_validation.hpp"

namespace tubempc::app {

namespace {
nlohmann::json blockJson(const ValidationBlock& b) {
  nlohmann::json j{{"rel_cost_diff", b.relCostDiff},
                   {"max_primal_diff", b.maxPrimalDiff},
                   {"ipopt_status", b.ipoptStatus},
                   {"ipopt_iterations", b.ipoptIterations},
                   {"ipopt_cost", b.ipoptCost},
                   {"ipopt_violation", b.ipoptViolation},
                   {"ipopt_seconds", b.ipoptSeconds},
                   {"sqp_status", b.sqpStatus},
                   {"sqp_iterations", b.sqpIterations},
                   {"sqp_converged", b.sqpConverged},
                   {"sqp_last_step_norm", b.sqpLastStepNorm},
                   {"sqp_cost", b.sqpCost},
                   {"sqp_violation", b.sqpViolation},
                   {"sqp_seconds", b.sqpSeconds},
                   {"problem",
                    {{"N", b.dims.N},
                     {"steps", b.dims.steps},
                     {"terminal_residuals", b.dims.nrT},
                     {"terminal_constraints", b.dims.nhT}}}};
  if (!b.gains.empty()) j["gains"] = b.gains;
  if (!std::isnan(b.terminalMinSlack)) j["terminal_min_slack"] = b.terminalMinSlack;
  return j;
}
}  // namespace

int runValidate(const ValidateArgs& a, std::ostream& out) {
  if (a.settings != "paper" && a.settings != "shipped" && a.settings != "both" &&
      a.settings != "all")
    throw InvalidInput("validate: --settings must be paper, shipped, both or all");
  const ScenarioConfig cfg = a.config.empty() ? defaultScenario() : loadScenario(a.config);
  ValidationOptions o;
  o.ceOnly = a.ceOnly;
  o.sqpIterations = a.sqpIterations;
  o.ipoptIterations = a.ipoptIterations;
  o.tol = a.tol;
  o.paper = a.settings != "shipped";
  o.shipped = a.settings != "paper";
  o.full = a.settings == "all";
  const ValidationReport rep = scenarioValidation(cfg, o);
  if (rep.blocks.empty())
    throw InvalidInput("validate: model " + cfg.model.name +
                       " has no paper settings: use --settings shipped");
  const bool pass = rep.pass();
  nlohmann::json j;
  j["model"] = rep.model;
  for (const ValidationBlock& b : rep.blocks) j[b.name] = blockJson(b);
  j["tolerance"] = a.tol;
  j["pass"] = pass;
  if (a.json) {
    out << j.dump() << "\n";
  } else {
    out << std::setprecision(6);
    for (auto& [name, r] : j.items()) {
      if (!r.is_object()) continue;
      out << name << ": rel_cost_diff " << r["rel_cost_diff"].get<double>() << ", max_primal_diff "
          << r["max_primal_diff"].get<double>() << ", violations SQP "
          << r["sqp_violation"].get<double>() << " Ipopt " << r["ipopt_violation"].get<double>()
          << ", Ipopt " << r["ipopt_status"].get<std::string>() << " (" << r["ipopt_iterations"]
          << " it), SQP " << r["sqp_status"].get<std::string>() << " (" << r["sqp_iterations"]
          << " it)\n";
    }
    out << (pass ? "agree" : "DO NOT AGREE") << " (tolerance " << a.tol << ")\n";
  }
  return pass ? 0 : 1;
}

}  // namespace tubempc::app
