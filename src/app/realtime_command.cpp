// `tubempc realtime`: the hierarchical controller of any registered model on two threads in
// real time (sim/realtime_runner.hpp, docs/realtime.md), reported as text or JSON; exits 1 when
// the tube guarantee was broken (a tube exit, a constraint or input-bound violation) or its
// assumption on the low level's rate was (a hold fault).
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tubempc/app/commands.hpp"
#include "tubempc/app/rti_samples.hpp"
#include "tubempc/compose/dispatch.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/sim/realtime_run.hpp"

namespace tubempc::app {

namespace {

nlohmann::json threadJson(const ThreadRequest& asked, const ThreadGrant& got) {
  return {{"asked",
           {{"policy", asked.realtime ? "fifo" : "normal"},
            {"priority", asked.realtime ? asked.priority : 0},
            {"cpu", asked.cpu}}},
          {"granted", {{"policy", got.policy}, {"priority", got.priority}, {"cpu", got.cpu}}},
          {"refused", got.refused}};
}

nlohmann::json schedulingJson(const SchedulingReport& s) {
  return {
      {"fast_loop", threadJson(s.asked.fast, s.fast)},
      {"mpc_thread", threadJson(s.asked.mpc, s.mpc)},
      {"memory",
       {{"asked", s.asked.lockMemory}, {"locked", s.memoryLocked}, {"refused", s.memoryRefused}}}};
}

std::string threadText(const char* name, const ThreadGrant& g) {
  std::string t = std::string(name) + " " + g.policy;
  if (g.policy == "fifo") t += " " + std::to_string(g.priority);
  t += g.cpu >= 0 ? " on core " + std::to_string(g.cpu) : " unpinned";
  if (!g.refused.empty()) t += " (refused: " + g.refused + ")";
  return t;
}

}  // namespace

int runRealtimeCommand(const RealtimeArgs& a, std::ostream& out) {
  if (!(a.run.duration > 0 && a.run.duration <= 600))
    throw InvalidInput("realtime: --duration must be in (0, 600] s (got " +
                       std::to_string(a.run.duration) + ")");
  const ScenarioConfig cfg = a.config.empty() ? defaultScenario() : loadScenario(a.config);
  const RealtimeOutcome o = scenarioRealtime(cfg, a.run);
  const RealtimeOptions& ro = o.options;
  const RealtimeReport& r = o.loop;
  const RunResult& res = o.plant;
  const int notPublished = o.notPublished, withoutActive = o.withoutActive;
  const auto& byOutcome = o.byOutcome;
  const auto& byCause = o.byCause;
  auto ms = [](const Percentiles& p) {
    return nlohmann::json{
        {"median", p.median * 1e-3}, {"p99", p.p99 * 1e-3}, {"max", p.max * 1e-3}};
  };
  const bool failed = o.failed();
  std::ostringstream verdict, published;
  published << std::setprecision(4) << "the high level published " << r.published << " of "
            << r.mpcUpdates << " tubes (" << r.deadlineMisses << " deadline misses, latency p99 "
            << r.mpcLatencyUs.p99 * 1e-3 << " ms against tube.delay = " << ro.latencyBound * 1e3
            << " ms)" << (res.expiredSteps > 0 ? ", and the plant ran past every tube" : "");
  // A broken guarantee or a hold fault first; a collapse is named with it, never hidden.
  if (o.guaranteeBroken())
    verdict << "FAILED: the tube guarantee was broken";
  else if (o.holdFault())
    verdict << "FAILED: the low level held its input longer than sim.max_hold";
  if (o.collapsed())
    verdict << (o.guaranteeBroken() || o.holdFault() ? "; COLLAPSED: " : "COLLAPSED: ")
            << published.str();
  if (!failed) verdict << "ok";
  nlohmann::json why = nlohmann::json::object();
  for (int i = 1; i < 5; ++i) why[to_string(static_cast<TubeUpdate>(i))] = byOutcome[i];
  for (int i = 1; i < 6; ++i) why[to_string(static_cast<CertifyStatus>(i))] = byCause[i];
  const nlohmann::json j{{"duration_s", ro.duration},
                         {"fine_period_us", ro.finePeriod * 1e6},
                         {"mpc_period_s", ro.mpcPeriod},
                         {"latency_bound_s", ro.latencyBound},
                         {"model", cfg.model.name},
                         {"disturbance", choiceName(cfg.sim.disturbance)},
                         {"disturbance_scale", cfg.sim.disturbanceScale},
                         {"fast_loop_hz", r.fastRateHz},
                         {"fast_steps", r.fastSteps},
                         {"fast_overruns", r.overruns},
                         {"max_hold_s", ro.maxHold},
                         {"longest_hold_us", r.longestHoldUs},
                         {"hold_faults", r.holdFaults},
                         {"fast_page_faults", r.fastPageFaults},
                         {"mpc_page_faults", r.mpcPageFaults},
                         {"scheduling", schedulingJson(r.scheduling)},
                         {"jitter_us", percentileJson(r.periodJitterUs)},
                         {"mpc_updates", r.mpcUpdates},
                         {"mpc_latency_ms", ms(r.mpcLatencyUs)},
                         {"deadline_misses", r.deadlineMisses},
                         {"published", r.published},
                         {"not_published", notPublished},
                         {"not_published_by_reason", why},
                         {"handover_rejects", r.handoverRejects},
                         {"samples_without_active_tube", withoutActive},
                         {"mpc_overruns", r.mpcOverruns},
                         {"tube_exits", res.tubeExits},
                         {"max_tube_ratio", res.maxTubeRatio},
                         {"max_violation", res.maxExcess},
                         {"input_bound_violations", res.inputViolations},
                         {"tail_steps", res.tailSteps},
                         {"terminal_set_steps", res.terminalSteps},
                         {"expired_steps", res.expiredSteps},
                         {"ok", !failed},
                         {"verdict", verdict.str()}};
  if (a.json) {
    out << j.dump() << "\n";
  } else {
    out << "realtime: " << verdict.str() << "\n";
    out << std::setprecision(4) << "scheduling: " << threadText("fast loop", r.scheduling.fast)
        << "; " << threadText("MPC thread", r.scheduling.mpc) << "; memory "
        << (r.scheduling.memoryLocked       ? std::string("locked")
            : r.scheduling.asked.lockMemory ? "not locked (" + r.scheduling.memoryRefused + ")"
                                            : std::string("not locked (not asked)"))
        << "\nfast loop: " << r.fastRateHz << " Hz (target " << 1.0 / ro.finePeriod
        << "), period jitter median " << r.periodJitterUs.median << " us, p99 "
        << r.periodJitterUs.p99 << ", max " << r.periodJitterUs.max << ", " << r.overruns
        << " overruns; longest hold " << r.longestHoldUs << " us of " << ro.maxHold * 1e6
        << " allowed, " << r.holdFaults << " hold faults\nMPC: " << r.mpcUpdates
        << " samples, latency median " << r.mpcLatencyUs.median * 1e-3 << " ms, p99 "
        << r.mpcLatencyUs.p99 * 1e-3 << ", max " << r.mpcLatencyUs.max * 1e-3 << " (bound "
        << ro.latencyBound * 1e3 << " ms); " << r.published << " published, " << notPublished
        << " not published, " << r.deadlineMisses << " deadline misses, " << r.handoverRejects
        << " hand-over rejects\nplant (" << choiceName(cfg.sim.disturbance)
        << " disturbance): " << res.tubeExits << " tube exits (max (x-q)^T Q^-1 (x-q) "
        << res.maxTubeRatio << "), max constraint value " << res.maxExcess << ", "
        << res.inputViolations << " input-bound violations, " << res.tailSteps
        << " steps on a backup tail, " << res.terminalSteps
        << " in the invariant set after a tube, " << res.expiredSteps << " expired\n";
  }
  return failed ? 1 : 0;
}

}  // namespace tubempc::app
