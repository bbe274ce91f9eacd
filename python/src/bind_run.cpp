// run(), partial() and merge(): campaigns as `tubempc run` computes them (app/campaign.hpp),
// with the summary as a dict and the recorded trajectories as numpy arrays.
#include <pybind11/stl.h>

#include <algorithm>
#include <sstream>

#include "bindings.hpp"
#include "convert.hpp"
#include "tubempc/app/campaign.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/core/error.hpp"
#include "tubempc/scenario/model_registry.hpp"
#include "tubempc/sim/memory_estimate.hpp"

namespace tubempc::python {

namespace {

struct RunRequest {
  std::string controller = "both";
  int runs = -1;
  long long seed = -1;
  int jobs = 0;
  int recordRuns = 50;
  double recordEvery = 0.01;
  int shard = 0, shards = 1;
};

// The scenario with run()'s overrides and the options, as `tubempc run` resolves them.
ScenarioConfig resolve(const py::object& config, const RunRequest& r, ScenarioRunOptions& opt) {
  ScenarioConfig cfg = toConfig(config);
  if (r.runs >= 0) cfg.sim.runs = r.runs;
  if (r.seed >= 0) cfg.sim.seed = static_cast<std::uint64_t>(r.seed);
  opt = app::campaignOptions(cfg, r.controller, r.jobs, "run");
  return cfg;
}

// The results: the summary (summary.json's dict) and the recorded closed loops as arrays.
py::dict resultsDict(const ScenarioConfig& cfg, const app::RunOutcome& o) {
  const ModelEntry& model = findModel(cfg.model.name);
  const int nx = model.nx, nu = model.nu;
  py::dict out;
  out["summary"] = toPython(app::runSummary(cfg, o));
  const auto controller = [&](const ControllerResult& c, bool tube) {
    py::dict d;
    d["nominal"] = trajectoryDict(c.nominal, tube, nx, nu);
    py::list recorded;
    for (const RunResult& r : c.recorded) recorded.append(trajectoryDict(r, tube, nx, nu));
    d["runs"] = recorded;
    // Per recorded run (index = run), the figures the summary aggregates over every run.
    std::vector<double> excess, finalError, cost;
    std::vector<int> exits, fallbacks, samples;
    for (const RunResult& r : c.recorded) {
      excess.push_back(r.maxExcess);
      finalError.push_back(r.finalError);
      cost.push_back(r.trackingCost);
      exits.push_back(r.tubeExits);
      fallbacks.push_back(r.fallbacks);
      samples.push_back(r.samples);
    }
    const auto arr = [](const auto& v) {
      return py::array(static_cast<py::ssize_t>(v.size()), v.data());
    };
    d["max_excess"] = arr(excess);
    d["final_error"] = arr(finalError);
    d["tracking_cost"] = arr(cost);
    d["tube_exits"] = arr(exits);
    d["fallbacks"] = arr(fallbacks);
    d["samples"] = arr(samples);
    if (tube) d["published_tubes"] = tubeRowsDict(c.nominal.tubes, nx);
    return d;
  };
  if (o.result.ce.ran) out["ce"] = controller(o.result.ce, false);
  if (o.result.tube.ran) {
    out[app::tubeKey(cfg)] = controller(o.result.tube, true);
    out["initial_tube"] = tubeRowsDict(o.result.initialTube, nx);
  }
  return out;
}

// Runs the campaign with the GIL released (opt: from resolve); `progress(done, total)` is called
// with it held.
app::RunOutcome runOutcome(const ScenarioConfig& cfg, ScenarioRunOptions opt, const RunRequest& r,
                           const py::object& config, const py::object& progress) {
  if (r.recordRuns < 0) throw InvalidInput("run: record_runs must be >= 0");
  if (!(r.recordEvery > 0)) throw InvalidInput("run: record_every must be > 0");
  opt.recordRuns = r.recordRuns;
  opt.recordEvery = r.recordEvery;
  if (r.shards < 1 || r.shards > limits::kMaxShards || r.shard < 0 || r.shard >= r.shards)
    throw InvalidInput("run: shard must satisfy 0 <= shard < shards <= " +
                       std::to_string(limits::kMaxShards));
  opt.shard = r.shard;
  opt.shards = r.shards;
  const std::string name = config.is_none() ? "embedded default"
                           : py::isinstance<py::dict>(config)
                               ? "config dict"
                               : py::cast<std::string>(py::str(config));
  checkMemory(cfg, {opt.jobs, opt.ce, opt.tube, opt.recordRuns, opt.recordEvery}, name);
  std::string callbackError;  // written with the GIL held, which serialises the callbacks
  if (!progress.is_none())
    opt.progress = [&](int done, int total) {
      py::gil_scoped_acquire gil;
      if (!callbackError.empty()) return;
      try {
        progress(done, total);
      } catch (py::error_already_set& e) {
        callbackError = e.what();
      }
    };
  app::RunOutcome o;
  {
    py::gil_scoped_release release;
    o = app::runCampaign(cfg, opt, name, r.controller);
  }
  if (!callbackError.empty()) throw std::runtime_error("run: progress callback: " + callbackError);
  return o;
}

// `run`'s files for the campaign in the directory `out` (str or os.PathLike).
void writeTo(const py::object& out, const ScenarioConfig& cfg, const app::RunOutcome& o,
             bool figures) {
  const std::string dir = py::cast<std::string>(py::module_::import("os").attr("fspath")(out));
  py::gil_scoped_release release;
  std::ostringstream ignored;
  app::writeCampaign(cfg, o, dir, figures, ignored);
}

}  // namespace

void bindRun(py::module_& m) {
  m.def(
      "run",
      [](const py::object& config, const std::string& controller, int runs, long long seed,
         int jobs, int recordRuns, double recordEvery, const py::object& progress,
         const py::object& out, bool figures) {
        const RunRequest r{controller, runs, seed, jobs, recordRuns, recordEvery, 0, 1};
        ScenarioRunOptions opt;
        const ScenarioConfig cfg = resolve(config, r, opt);
        const app::RunOutcome o = runOutcome(cfg, opt, r, config, progress);
        if (!out.is_none()) writeTo(out, cfg, o, figures);
        return resultsDict(cfg, o);
      },
      py::arg("config") = py::none(), py::kw_only(), py::arg("controller") = "both",
      py::arg("runs") = -1, py::arg("seed") = -1, py::arg("jobs") = 0, py::arg("record_runs") = 50,
      py::arg("record_every") = 0.01, py::arg("progress") = py::none(), py::arg("out") = py::none(),
      py::arg("figures") = false);

  m.def(
      "run_partial",
      [](const py::object& config, int shard, int shards, const std::string& controller, int runs,
         long long seed, int jobs, int recordRuns, double recordEvery, const py::object& progress) {
        const RunRequest r{controller, runs, seed, jobs, recordRuns, recordEvery, shard, shards};
        ScenarioRunOptions opt;
        const ScenarioConfig cfg = resolve(config, r, opt);
        const app::RunOutcome o = runOutcome(cfg, opt, r, config, progress);
        py::gil_scoped_release release;
        return app::partialJson(o).dump();
      },
      py::arg("config"), py::arg("shard"), py::arg("shards"), py::kw_only(),
      py::arg("controller") = "both", py::arg("runs") = -1, py::arg("seed") = -1,
      py::arg("jobs") = 1, py::arg("record_runs") = 50, py::arg("record_every") = 0.01,
      py::arg("progress") = py::none());

  m.def(
      "merge",
      [](const std::vector<std::string>& partials, const py::object& out, bool figures) {
        app::RunOutcome o;
        ScenarioConfig cfg;
        {
          py::gil_scoped_release release;
          std::vector<app::RunOutcome> parts;
          for (std::size_t i = 0; i < partials.size(); ++i) {
            const std::string source = "merge: partial " + std::to_string(i);
            nlohmann::json j;
            try {
              j = nlohmann::json::parse(partials[i]);
            } catch (const nlohmann::json::exception& e) {
              throw InvalidInput(source + " is not JSON (" + e.what() + ")");
            }
            parts.push_back(app::partialFromJson(j, source));
          }
          o = app::mergePartials(std::move(parts));
          cfg = parseScenario(o.configToml, "merge: the shards' scenario");
        }
        if (!out.is_none()) writeTo(out, cfg, o, figures);
        return resultsDict(cfg, o);
      },
      py::arg("partials"), py::kw_only(), py::arg("out") = py::none(), py::arg("figures") = false);
}

}  // namespace tubempc::python
