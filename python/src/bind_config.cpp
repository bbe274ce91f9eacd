// models() and config(): the registered models and a scenario as a dict of TOML tables.
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "convert.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/scenario/model_registry.hpp"

namespace tubempc::python {

void bindConfig(py::module_& m) {
  m.def(
      "models",
      [] {
        py::list out;
        for (const ModelEntry* e : registeredModels()) {
          py::dict d;
          d["name"] = std::string(e->name);
          d["summary"] = std::string(e->summary);
          d["nx"] = e->nx;
          d["nu"] = e->nu;
          d["nw"] = e->nw;
          out.append(d);
        }
        return out;
      },
      "The registered models (models/<name>/): name, summary, nx, nu, nw.");
  m.def(
      "config_toml", [](const py::object& source) { return toToml(toConfig(source)); },
      py::arg("source") = py::none(),
      "Every key of the scenario as TOML: source None (the embedded default), a TOML path or a "
      "dict of TOML tables (the model's defaults for the keys not given).");
}

}  // namespace tubempc::python
