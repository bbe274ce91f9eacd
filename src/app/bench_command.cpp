// `tubempc bench [CONFIG]`: per-RTI latency of certainty-equivalent and tube MPC of the
// config's model in a closed loop (the paper's Table II split), median / p99 / max over many
// RTIs (sim/rti_bench.hpp), with the scenario's (shipped) settings; for the quadrotor also with
// the paper's settings (its entry's reference rows).
#include <iomanip>
#include <nlohmann/json.hpp>

#include "tubempc/app/commands.hpp"
#include "tubempc/app/rti_samples.hpp"
#include "tubempc/compose/dispatch.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/sim/rti_bench.hpp"

namespace tubempc::app {

namespace {
nlohmann::json rowJson(const RtiBenchRow& r) {
  RtiTimings<ExactSamples> s;
  for (const RtiInfo& i : r.infos) s.add(i);
  nlohmann::json j = rtiTableJson(s);
  j["rti_status"] = rtiStatusJson(s);  // what failed, and how
  j["settings"] = {{"N", r.dims.N},
                   {"steps", r.dims.steps},
                   {"iterations", r.loop.iterations},
                   {"period", r.loop.period},
                   {"terminal_residuals", r.dims.nrT},
                   {"terminal_constraints", r.dims.nhT},
                   {"restart_on_failure", r.loop.restartOnFailure}};
  j["flights"] = r.flights;
  j["infeasible_ends"] = r.infeasibleEnds;
  return j;
}

// ": step rejected 1, ..." for the statuses other than ok (what `--json`'s rti_status holds).
std::string failedStatuses(const nlohmann::json& byStatus) {
  std::string s;
  for (const auto& [status, n] : byStatus.items())
    if (status != to_string(RtiStatus::Ok))
      s += (s.empty() ? ": " : ", ") + status + " " + std::to_string(n.get<int>());
  return s;
}
}  // namespace

int runBench(const BenchArgs& a, std::ostream& out) {
  if (a.ceRtis < 1 || a.tubeRtis < 1)
    throw InvalidInput("bench: --ce-rtis and --tube-rtis must be >= 1");
  const ScenarioConfig cfg = a.config.empty() ? defaultScenario() : loadScenario(a.config);
  const RtiBenchReport rep = scenarioBench(cfg, a.ceRtis, a.tubeRtis, a.seed);
  nlohmann::json j;
  j["model"] = rep.model;
  std::vector<std::string> names;
  for (const RtiBenchRow& r : rep.rows) {
    j[r.name] = rowJson(r);
    names.push_back(r.name);
  }
  j["machine"] = {{"compiler", __VERSION__},
#ifdef __AVX2__
                  {"avx2", true},
#else
                  {"avx2", false},
#endif
                  {"threads", 1}};
  for (const auto& [k, v] : rep.referenceUs) j["paper_us"][k] = v;
  if (a.json) {
    out << j.dump() << "\n";
  } else {
    out << std::fixed << std::setprecision(1);
    out << "bench: " << rep.model << "\n";
    for (const std::string& c : names) {
      const auto& r = j[c];
      out << c << ": RTI median " << r["rti_us"]["median"].get<double>() << " us, p99 "
          << r["rti_us"]["p99"].get<double>() << ", max " << r["rti_us"]["max"].get<double>()
          << " over " << r["rtis"] << " RTIs (" << r["failed_rtis"] << " failed"
          << failedStatuses(r["rti_status"]) << "); feedback median "
          << r["feedback_us"]["median"].get<double>() << " us; integration "
          << r["phases_us"]["integration"].get<double>() << ", condensing "
          << r["phases_us"]["condensing"].get<double>() << ", QP "
          << r["phases_us"]["qp"].get<double>() << ", other "
          << r["phases_us"]["other"].get<double>();
      if (r["infeasible_ends"].get<int>() > 0)
        out << "; " << r["flights"] << " flights from x0, " << r["infeasible_ends"]
            << " ended by an infeasible RTI (not timed)";
      out << "\n";
    }
  }
  return 0;
}

}  // namespace tubempc::app
