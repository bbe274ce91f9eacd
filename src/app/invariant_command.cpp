// `tubempc invariant [CONFIG]`: the robust invariant terminal set of the scenario's target
// (docs/invariant.md), checked in double precision and by simulation.
#include <iomanip>
#include <nlohmann/json.hpp>

#include "tubempc/app/commands.hpp"
#include "tubempc/config/load_scenario.hpp"
#include "tubempc/config/quadrotor_from_config.hpp"
#include "tubempc/core/timer.hpp"
#include "tubempc/model/quadrotor_bounder.hpp"
#include "tubempc/sim/invariant_sim.hpp"
#include "tubempc/sim/quadrotor_instances.hpp"  // the shared instances

namespace tubempc::app {

namespace {
constexpr double kSimTol = 1e-6;  // the RK4 plant's error on the boundary (docs/invariant.md)

std::vector<double> asVector(const VecX& v) { return {v.data(), v.data() + v.size()}; }
}  // namespace

int runInvariant(const InvariantArgs& a, std::ostream& out) {
  const ScenarioConfig cfg = a.config.empty() ? defaultScenario() : loadScenario(a.config);
  const Quadrotor m(quadrotorParams(cfg.model));
  Stopwatch sw;
  const auto set = invariantSet(cfg, m, a.grid);
  const double seconds = sw.us() * 1e-6;
  if (set.status != InvariantStatus::Ok) {
    if (a.json)
      out << nlohmann::json{{"error", to_string(set.status)}, {"lmis", set.lmis}}.dump() << "\n";
    else
      out << "invariant set: " << to_string(set.status) << " (" << set.lmis << " LMIs)\n";
    return 1;
  }
  InvariantSimOptions so;
  so.starts = a.starts;
  const InvariantSimResult sim = simulateInvariantSet(m, set, so);
  const bool held =
      set.check.ok() && sim.finite && sim.maxRatio <= 1 + kSimTol && sim.inputViolations == 0;
  const auto& c = set.check;
  if (a.json) {
    nlohmann::json j{{"trace", set.trace},
                     {"max_eig_phi", c.maxEigPhi},
                     {"input_margin_min", c.inputMarginMin},
                     {"state_margin_min", c.stateMarginMin},
                     {"lambda", set.lambda},
                     {"kappa", set.kappa},
                     {"radius", set.radius},
                     {"lmis", set.lmis},
                     {"verified", set.verified},
                     {"seconds", seconds},
                     {"sim_starts", so.starts},
                     {"sim_max_ratio", sim.maxRatio},
                     {"sim_input_violations", sim.inputViolations},
                     {"held", held}};
    j["x_ref"] = asVector(set.xref);
    j["u_ref"] = asVector(set.uref);
    j["Q_ref_diag"] = asVector(set.Q.diagonal());
    for (int i = 0; i < set.Q.rows(); ++i) j["Q_ref"].push_back(asVector(set.Q.row(i).transpose()));
    for (int i = 0; i < set.K.rows(); ++i) j["K_ref"].push_back(asVector(set.K.row(i).transpose()));
    out << j.dump() << "\n";
  } else {
    out << std::setprecision(6) << "invariant set at x_ref (bounder " << cfg.tube.bounder
        << "): trace " << set.trace << ", lambda " << set.lambda << ", kappa " << set.kappa
        << ", D " << set.radius << "\n  max eig Phi " << c.maxEigPhi << ", input margin "
        << c.inputMarginMin << ", state margin " << c.stateMarginMin << " (" << set.lmis
        << " LMIs, " << seconds << " s)\n  simulated from " << so.starts
        << " boundary points, adversarial: max ratio " << sim.maxRatio << ", input violations "
        << sim.inputViolations << "\n  " << (held ? "invariant" : "NOT INVARIANT") << "\n";
  }
  return held ? 0 : 1;
}

}  // namespace tubempc::app
