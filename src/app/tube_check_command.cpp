// `tubempc tube-check [CONFIG]`: the heuristic tube of the config's model along a clipped LQR
// path from task.x0 to task.xref, checked by Monte Carlo (docs/tube.md).
#include <iomanip>
#include <nlohmann/json.hpp>

#include "tubempc/app/commands.hpp"
#include "tubempc/compose/dispatch.hpp"
#include "tubempc/compose/load_scenario.hpp"

namespace tubempc::app {

namespace {
constexpr double kRatioTol = 1e-6;  // see docs/tube.md: what the discretisation needs
}

void addTubeCheckOptions(CLI::App& cmd, TubeCheckArgs& a) {
  auto& s = a.scenario;
  cmd.add_option("--runs", s.check.runs, "number of simulated trajectories")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd.add_option("--seed", s.check.seed, "random seed")->capture_default_str();
  cmd.add_option("config", a.config, "scenario TOML (default: the embedded default scenario)");
  cmd.add_option("--bounder", a.bounder,
                 "nonlinearity bounder, one the config's model has (default: its tube.bounder; "
                 "docs/bounder.md)");
  cmd.add_flag("--json", a.json, "print one JSON object");
  cmd.add_option("--horizon", s.horizon, "tube horizon [the model's time unit]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd.add_option("--intervals", s.intervals, "hold intervals")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd.add_option("--steps", s.steps, "RK4 steps per interval of the heuristic tube")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd.add_option("--fine-step", s.check.fineStep,
                 "plant and low-level period [the model's time unit]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd.add_option("--disturbance-hold", s.check.disturbanceHold,
                 "piecewise-constant disturbance period [the model's time unit]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd.add_option("--disturbance-scale", s.check.disturbanceScale,
                 "simulate with W scaled by this factor (> 1 leaves the design set)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--centre-margin", s.centreMargin,
                 "keep the centre input this fraction of each half-range inside U")
      ->check(CLI::Range(0.0, 0.99))
      ->capture_default_str();
  cmd.add_option("--eps", a.eps, "Q(0) = eps I (default: the scenario's tube.eps)")
      ->check(CLI::PositiveNumber);
  cmd.add_option("--jobs", s.check.jobs, "worker threads")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
}

LqrTubeCheck tubeCheckDefaults(const ScenarioConfig& c) {
  LqrTubeCheck s;
  s.eps = c.tube.eps;  // the start tube the controller would start from
  return s;
}

nlohmann::json tubeCheckJson(const TubeCheckReport& rep, const LqrTubeCheck& s) {
  if (rep.status != HeuristicStatus::Ok) return {{"error", to_string(rep.status)}, {"held", false}};
  const auto& r = rep.result;
  const bool held = r.ok && r.maxTubeRatio <= 1.0 + kRatioTol && r.inputBoundViolations == 0 &&
                    r.fineGridViolations7 == 0 && r.fineGridIndefinite == 0;
  nlohmann::json j{{"runs", r.runs},
                   {"seed", s.check.seed},
                   {"bounder", rep.bounder},
                   {"max_tube_ratio", r.maxTubeRatio},
                   {"input_bound_violations", r.inputBoundViolations},
                   {"tube_radius_end", r.tubeRadiusEnd}};
  j["max_tube_ratio_by_disturbance"] = {
      {"uniform", r.maxRatio[0]}, {"boundary", r.maxRatio[1]}, {"adversarial", r.maxRatio[2]}};
  j["max_tube_ratio_after_start"] = r.maxRatioAfterStart;
  j["fine_step"] = s.check.fineStep;
  j["eps"] = s.eps;
  j["fine_steps"] = r.fineSteps;
  j["fine_grid_violations_7"] = r.fineGridViolations7;
  j["fine_grid_indefinite_Q"] = r.fineGridIndefinite;
  j["ratio_tolerance"] = kRatioTol;
  j["held"] = held;
  for (std::size_t k = 0; k < rep.intervals.size(); ++k) {
    const auto& h = rep.intervals[k];
    j["intervals"].push_back({{"lambda", h.lambda},
                              {"kappa", h.kappa},
                              {"alpha", h.alpha},
                              {"u_x", rep.centreInputs[k]},
                              {"hurwitz_unscaled", h.hurwitzUnscaled},
                              {"hurwitz_scaled", h.hurwitzScaled},
                              {"worst_violation_7", h.worstViolation7}});
  }
  j["seconds"] = rep.seconds;
  return j;
}

int runTubeCheck(const TubeCheckArgs& a, std::ostream& out) {
  ScenarioConfig cfg = a.config.empty() ? defaultScenario() : loadScenario(a.config);
  if (!a.bounder.empty()) {
    cfg.tube.bounder = a.bounder;
    validateScenario(cfg, "--bounder");  // one the model has
  }
  LqrTubeCheck check = a.scenario;
  check.eps = a.eps.value_or(cfg.tube.eps);
  check.validate();
  const TubeCheckReport rep = scenarioTubeCheck(cfg, check);
  const auto& r = rep.result;
  if (rep.status != HeuristicStatus::Ok) {
    if (a.json)
      out << nlohmann::json{{"error", to_string(rep.status)}}.dump() << "\n";
    else
      out << "heuristic tube failed: " << to_string(rep.status) << "\n";
    return 1;
  }
  const nlohmann::json j = tubeCheckJson(rep, check);
  const bool held = j["held"].get<bool>();
  if (a.json) {
    out << j.dump() << "\n";
  } else {
    out << std::setprecision(6);
    out << "tube check: " << cfg.model.name << ", bounder " << rep.bounder << ", " << r.runs
        << " runs, seed " << a.scenario.check.seed << ", fine step " << a.scenario.check.fineStep
        << ", eps " << check.eps << "\n";
    for (std::size_t k = 0; k < rep.intervals.size(); ++k) {
      const auto& h = rep.intervals[k];
      out << "  interval " << k << ": lambda " << h.lambda << ", kappa " << h.kappa << ", alpha "
          << h.alpha << (h.hurwitzScaled ? "" : " (A_hat - G K not Hurwitz)") << "\n";
    }
    out << "  max (x-q)^T Q^-1 (x-q): " << r.maxTubeRatio << " (uniform " << r.maxRatio[0]
        << ", boundary " << r.maxRatio[1] << ", adversarial " << r.maxRatio[2]
        << "; after t = 0: " << r.maxRatioAfterStart << ")\n";
    out << "  input-bound violations: " << r.inputBoundViolations
        << ", fine-grid (7) violations: " << r.fineGridViolations7 << "\n";
    out << "  tube radius at T (sqrt diag Q):";
    for (double d : r.tubeRadiusEnd) out << " " << d;
    out << "\n  " << (held ? "tube held" : "TUBE FAILED") << " (" << rep.seconds << " s)\n";
  }
  return held ? 0 : 1;
}

}  // namespace tubempc::app
