// `tubempc doctor`: the scenario doctor (docs/doctor.md). Before a campaign, in seconds: does a
// start tube exist, how much room it leaves each constraint, how large a W it takes, the
// invariant set, the high level's latency against tube.delay, and a few adversarial runs. Each
// finding names the key to change; the verdict predicts what `run` and `realtime` will do.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <memory>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include "tubempc/app/campaign.hpp"
#include "tubempc/app/commands.hpp"
#include "tubempc/compose/dispatch.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/core/error.hpp"
#include "tubempc/core/format.hpp"
#include "tubempc/core/timer.hpp"
#include "tubempc/scenario/disturbance_scale.hpp"
#include "tubempc/scenario/model_registry.hpp"
#include "tubempc/sim/invariant_report.hpp"
#include "tubempc/sim/scenario_controller.hpp"

namespace tubempc::app {

using nlohmann::json;

namespace {

struct Finding {
  std::string check, status, message;  ///< status: ok | warn | fail
};

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

// Starts the tube controller (the certified start tube from task.x0); the error when it cannot.
std::unique_ptr<ScenarioController> start(const ScenarioConfig& c, std::string& error) {
  try {
    return makeController(c, "tube");
  } catch (const InvalidInput& e) {
    error = e.what();
    return nullptr;
  }
}

// "s x Q_w": the doctor scales the shape matrix; the half-widths grow by sqrt(s).
std::string scaled(double s) {
  return significant(s) + " x Q_w (half-widths x " + significant(std::sqrt(s)) + ")";
}

// A start tube size tube.eps (x 10^-1, 10, 10^-2, 10^2) from which the tube controller starts;
// 0 when none does.
double epsThatStarts(const ScenarioConfig& c) {
  for (double f : {0.1, 10.0, 0.01, 100.0}) {
    ScenarioConfig t = c;
    t.tube.eps = c.tube.eps * f;
    std::string ignored;
    if (start(t, ignored)) return t.tube.eps;
  }
  return 0.0;
}

// The start tube's room per state constraint: min over its samples of c_k - C_k^T q -
// sqrt(C_k^T Q C_k), where, and the largest share of the centre's margin its half-width takes.
json margins(const TubeGrid& g, const ModelInfo& info) {
  json rows = json::array();
  for (Eigen::Index k = 0; k < info.C.cols(); ++k) {
    const VecX ck = info.C.col(k);
    double best = INFINITY, at = 0, share = 0;
    for (std::size_t i = 0; i < g.t.size(); ++i) {
      const double centre = info.c(k) - ck.dot(g.q.row(static_cast<Eigen::Index>(i)).transpose());
      const double half = std::sqrt(std::max(0.0, ck.dot(g.Q[i] * ck)));
      if (centre - half < best) {
        best = centre - half;
        at = g.t[i];
      }
      if (centre > 0) share = std::max(share, half / centre);
    }
    rows.push_back({{"constraint", info.constraintText(static_cast<int>(k))},
                    {"margin", best},
                    {"t", at},
                    {"share", share}});
  }
  return rows;
}

// The largest scale s of W at which a start tube exists and certifies, to a factor 2^(1/8),
// searched over [1/256, 256] (without the terminal set: that is its own finding). A start that
// failed with the set but works at W without it is the set's failure, not W's: "set_only".
json largestScale(const ScenarioConfig& cfg, bool startsAtOne) {
  ScenarioConfig base = cfg;
  base.tube.terminalSet = TerminalSetUse::None;
  auto works = [&](double s) {
    ScenarioConfig c = base;
    scaleDisturbance(c, s);
    std::string error;
    return start(c, error) != nullptr;
  };
  const bool setOnly = !startsAtOne && base.tube.terminalSet != cfg.tube.terminalSet && works(1);
  startsAtOne = startsAtOne || setOnly;
  double lo = 0, hi = INFINITY;  // works at lo, fails at hi
  if (startsAtOne) {
    lo = 1;
    for (double s = 2; s <= 256 && !std::isfinite(hi); s *= 2) (works(s) ? lo : hi) = s;
  } else {
    hi = 1;
    for (double s = 0.5; s >= 1.0 / 256 && lo == 0; s /= 2) (works(s) ? lo : hi) = s;
  }
  if (lo > 0 && std::isfinite(hi))
    for (int i = 0; i < 3; ++i) {
      const double mid = std::sqrt(lo * hi);
      (works(mid) ? lo : hi) = mid;
    }
  json j{{"largest", lo}, {"bounded", std::isfinite(hi)}, {"set_only", setOnly}};
  if (lo > 0) {
    ScenarioConfig c = cfg;
    j["keys"] = scaleDisturbance(c, lo);
  }
  return j;
}

}  // namespace

int runDoctor(const DoctorArgs& a, std::ostream& out) {
  Stopwatch clock;
  const std::string source = a.config.empty() ? "embedded default" : a.config;
  ScenarioConfig cfg = a.config.empty() ? defaultScenario() : loadScenario(a.config);
  validateScenario(cfg, source);
  if (!cfg.tube.enabled)
    throw InvalidInput("doctor: " + source + ": tube.enabled = false: there is no tube to check");
  if (a.runs < 1 || a.runs > 64) throw InvalidInput("doctor: --runs must be in 1..64");
  const ModelEntry& entry = findModel(cfg.model.name);
  const ModelInfo info = entry.info(cfg);
  std::vector<Finding> found;
  json j{{"scenario", cfg.scenario}, {"config", source}, {"model", cfg.model.name}};

  // 1. The start tube and its room.
  std::string error;
  const std::unique_ptr<ScenarioController> ctrl = start(cfg, error);
  if (ctrl) {
    const json m = margins(ctrl->tube(false), info);
    j["start"] = {{"certified", true}, {"margins", m}};
    const json* tight = nullptr;
    for (const json& r : m)
      if (!tight || r["share"].get<double>() > (*tight)["share"].get<double>()) tight = &r;
    if (!tight) {
      found.push_back({"start tube", "ok", "certified from task.x0 (no state constraints)"});
    } else {
      const double share = (*tight)["share"];
      found.push_back({"start tube", share > 0.9 ? "warn" : "ok",
                       "certified from task.x0; its half-width takes up to " +
                           significant(100 * share, 2) + " % of the centre's margin to `" +
                           (*tight)["constraint"].get<std::string>() + "` (closest approach " +
                           significant((*tight)["margin"].get<double>()) +
                           " at t = " + significant((*tight)["t"].get<double>()) + ")" +
                           (share > 0.9 ? ": little room for a larger W or a faster task" : "")});
    }
  } else {
    j["start"] = {{"certified", false}, {"error", error}};
  }

  // 2. How large a W the start takes.
  const json w = largestScale(cfg, ctrl != nullptr);
  j["disturbance_scale"] = w;
  const double s = w["largest"];
  if (!ctrl) {
    std::string fix;
    if (w["set_only"].get<bool>()) {
      fix = ": the start tube exists without the terminal set (up to " + scaled(s) +
            "), so W is not the cause: see the invariant set's finding, or set "
            "tube.terminal_set = \"none\"";
    } else {
      // The start tube's size moves the multipliers' shift (method section 4) as much as W does.
      const double eps = epsThatStarts(cfg);
      j["start"]["eps_that_starts"] = eps > 0 ? json(eps) : json(nullptr);
      const std::string epsFix =
          eps > 0 ? "set tube.eps = " + significant(eps) + " (a start tube of that size certifies)"
                  : "";
      if (s > 0)
        fix = ": W is too large. A start tube exists up to " + scaled(s) + ": " +
              joined(w["keys"].get<std::vector<std::string>>()) +
              (eps > 0 ? "; or " + epsFix : "") +
              " (or raise tube.K_max: larger gains keep the tube smaller)";
      else if (eps > 0)
        fix = ": not even at W / 256, so not the disturbance, but the start tube's size: " + epsFix;
      else
        fix =
            ": not even at W / 256 nor at tube.eps x 10^-2 to 10^2, so neither the "
            "disturbance nor the start tube's size: check that task.x0 lies inside the "
            "state constraints and that the task can be reached within the input box";
    }
    found.push_back({"start tube", "fail", "no start tube: " + error + fix});
  } else {
    const bool bounded = w["bounded"];
    found.push_back({"disturbance", bounded && s < 1.3 ? "warn" : "ok",
                     std::string("a start tube exists up to ") + (bounded ? "" : "at least ") +
                         scaled(s) + " (" + joined(w["keys"].get<std::vector<std::string>>()) +
                         ")"});
  }

  // 3. The robust invariant set at the target.
  const InvariantReport set = scenarioInvariant(cfg, 3, 8);
  const bool wantSet = cfg.tube.terminalSet != TerminalSetUse::None;
  const bool setOk = set.status == InvariantStatus::Ok && set.check.ok();
  j["invariant_set"] = {{"status", to_string(set.status)},
                        {"verified", setOk},
                        {"state_margin", set.check.stateMarginMin},
                        {"input_margin", set.check.inputMarginMin},
                        {"trace", set.trace},
                        {"smallest_trace", set.smallestTrace}};
  if (set.status != InvariantStatus::Ok)
    found.push_back(
        {"invariant set", wantSet ? "fail" : "ok",
         "no robust invariant set at task.xref (" + invariantFailure(set) + ")" +
             (wantSet ? ": tube.terminal_set = \"" + std::string(choiceName(cfg.tube.terminalSet)) +
                            "\" needs one; that, or tube.terminal_set = "
                            "\"none\" (the backup tail alone)"
                      : " (tube.terminal_set = \"none\" does not use one)")});
  else
    found.push_back({"invariant set", !setOk && wantSet ? "fail" : "ok",
                     "found at task.xref: state margin " + significant(set.check.stateMarginMin) +
                         ", input margin " + significant(set.check.inputMarginMin) +
                         (setOk ? "" : " (not verified)")});

  // 4. A few adversarial runs: latency, the terminal set, the closed loop.
  if (ctrl) {
    ScenarioConfig c = cfg;
    c.sim.runs = a.runs;
    c.sim.disturbance = SimDisturbance::Adversarial;
    ScenarioRunOptions opt = campaignOptions(c, "tube", 1, source);
    opt.recordRuns = 0;
    const json t = runSummary(c, runCampaign(c, opt, source, "tube")).at(tubeKey(c));
    const double p99 = t["sample_us"]["p99"].get<double>() * 1e-6, delay = cfg.tube.loop.delay;
    j["latency_s"] = {
        {"median", t["sample_us"]["median"].get<double>() * 1e-6}, {"p99", p99}, {"delay", delay}};
    const double suggest = std::ceil(1.5 * p99 * 1e4) / 1e4;
    // The delay is in the model's time unit; `realtime` runs one unit as one wall-clock second
    // (docs/realtime.md), so the latency in seconds is compared with its number.
    const std::string& unit = info.timeUnit;
    const std::string delayText =
        "tube.delay = " + significant(delay) + " " + unit +
        (unit == "s"
             ? ""
             : " (`realtime` runs one " + unit +
                   " of the model in one wall-clock second: " + significant(delay * 1e3) + " ms)");
    if (p99 > delay)
      found.push_back(
          {"latency", "fail",
           "the high level takes " + significant(p99 * 1e3) +
               " ms (p99 of a sample: RTIs and certification) on this machine, above " + delayText +
               ": `realtime` would publish late or never. Set tube.delay = " +
               significant(suggest, 4) + " or more (the p99 and room for a slower host)"});
    else
      found.push_back({"latency", p99 > 0.8 * delay ? "warn" : "ok",
                       "p99 " + significant(p99 * 1e3) + " ms of the high level against " +
                           delayText +
                           (p99 > 0.8 * delay ? ": little room for a slower or busier host" : "")});
    const std::int64_t published =
        t["samples"].get<std::int64_t>() - t["fallbacks"].get<std::int64_t>();
    const std::int64_t inSet = t["tubes_ending_in_terminal_set"];
    j["terminal"] = {{"published", published}, {"ending_in_set", inSet}};
    if (cfg.tube.terminalSet == TerminalSetUse::Backup ||
        cfg.tube.terminalSet == TerminalSetUse::Soft)
      found.push_back(
          {"terminal set", inSet > 0 ? "ok" : "fail",
           std::to_string(inSet) + " of " + std::to_string(published) +
               " published tubes ended inside the invariant set" +
               (inSet > 0 ? ""
                          : ": with tube.terminal_set = \"" +
                                std::string(choiceName(cfg.tube.terminalSet)) +
                                "\" the set never carries the plant. Make it larger "
                                "(tube.terminal_set_size = \"largest\", "
                                "tube.terminal_set_radius), the horizon longer (tube.N), or "
                                "set tube.terminal_set = \"none\"")});
    j["closed_loop"] = t["verdict"];
    const std::string status = t["verdict"]["status"];
    found.push_back({"closed loop", status == "held" ? "ok" : "fail",
                     std::to_string(a.runs) +
                         " adversarial runs: " + t["verdict"]["headline"].get<std::string>()});
  }

  bool ok = true;
  json list = json::array();
  for (const Finding& f : found) {
    ok = ok && f.status != "fail";
    list.push_back({{"check", f.check}, {"status", f.status}, {"message", f.message}});
  }
  j["findings"] = list;
  j["verdict"] = ok ? "ok" : "fail";
  j["seconds"] = clock.us() * 1e-6;
  if (a.json) {
    out << j.dump(2) << "\n";
  } else {
    out << "doctor: " << cfg.scenario << " (" << source << ")\n";
    for (const Finding& f : found)
      out << "  " << std::left << std::setw(5)
          << (f.status == "ok"     ? "ok"
              : f.status == "warn" ? "WARN"
                                   : "FAIL")
          << " " << f.check << ": " << f.message << "\n";
    out << "doctor: " << (ok ? "ok" : "a failure is predicted") << " ("
        << significant(clock.us() * 1e-6, 2) << " s)\n";
  }
  return ok ? 0 : 1;
}

}  // namespace tubempc::app
