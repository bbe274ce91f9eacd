// tube_check() and invariant_set(): `tubempc tube-check --json` and `tubempc invariant --json`
// as dicts, from the same code.
#include <pybind11/eigen.h>

#include "bindings.hpp"
#include "convert.hpp"
#include "tubempc/app/commands.hpp"
#include "tubempc/compose/dispatch.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/sim/invariant_report.hpp"

namespace tubempc::python {

void bindChecks(py::module_& m) {
  m.def(
      "tube_check",
      [](const py::object& config, const std::string& bounder, int runs, long long seed,
         double horizon, int intervals, int steps, double fineStep, int jobs) {
        ScenarioConfig cfg = toConfig(config);
        if (!bounder.empty()) {
          cfg.tube.bounder = bounder;
          validateScenario(cfg, "bounder");  // one the model has
        }
        LqrTubeCheck s;
        s.horizon = horizon;
        s.intervals = intervals;
        s.steps = steps;
        s.check.runs = runs;
        s.check.seed = static_cast<std::uint64_t>(seed);
        s.check.fineStep = fineStep;
        s.check.jobs = jobs;
        s.validate();
        nlohmann::json j;
        {
          py::gil_scoped_release release;
          j = app::tubeCheckJson(scenarioTubeCheck(cfg, s), s);
        }
        return toPython(j);
      },
      py::arg("config") = py::none(), py::kw_only(), py::arg("bounder") = "", py::arg("runs") = 200,
      py::arg("seed") = 1, py::arg("horizon") = 0.6, py::arg("intervals") = 3, py::arg("steps") = 3,
      py::arg("fine_step") = 20e-6, py::arg("jobs") = 1,
      "The heuristic tube along a clipped LQR path from task.x0 to task.xref, checked by Monte "
      "Carlo: `tubempc tube-check --json`'s dict (\"held\": the tube held).");
  m.def(
      "invariant_set",
      [](const py::object& config, int grid, int starts) {
        const ScenarioConfig cfg = toConfig(config);
        nlohmann::json j;
        {
          py::gil_scoped_release release;
          j = app::invariantJson(cfg, scenarioInvariant(cfg, grid, starts));
        }
        return toPython(j);
      },
      py::arg("config") = py::none(), py::kw_only(), py::arg("grid") = 3, py::arg("starts") = 40,
      "The robust invariant set E(x_ref, Q_ref) of the scenario's target with its law K_ref: "
      "`tubempc invariant --json`'s dict (\"held\": invariant in the checks).");
}

}  // namespace tubempc::python
