// Conversions between Python objects and the library's types, shared by the bindings.
#pragma once
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <nlohmann/json.hpp>
#include <vector>

#include "tubempc/scenario/scenario.hpp"
#include "tubempc/sim/closed_loop.hpp"

namespace tubempc::python {

namespace py = pybind11;

/// A scenario from None (the embedded default), a TOML path (str or os.PathLike) or a dict of
/// TOML tables (keys as in docs/config.md; the model's defaults for the keys not given).
/// Throws InvalidInput naming the offending key.
ScenarioConfig toConfig(const py::object& source);

/// A JSON value as the Python value json.loads gives (null for non-finite numbers, as the
/// files hold).
py::object toPython(const nlohmann::json& j);

/// Rows of equal-length vectors as a 2-D float array (rows x cols; 0 x cols when empty).
py::array_t<double> rowsArray(const std::vector<const std::vector<double>*>& rows, int cols);

/// A closed loop's recorded trajectory: t, x, u (and q, Qdiag for the tube controller).
py::dict trajectoryDict(const RunResult& r, bool tube, int nx, int nu);

/// Tube rows (the Fig. 3 tube, published tubes): sample, t, q, Qdiag.
py::dict tubeRowsDict(const std::vector<TubeRow>& rows, int nx);

}  // namespace tubempc::python
