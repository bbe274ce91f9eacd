// Conversions between Python objects and the library's types (convert.hpp).
#include "convert.hpp"

#include <toml++/toml.h>

#include <sstream>
#include <string>

#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/core/error.hpp"

namespace tubempc::python {

namespace {

// A TOML scalar from bool, int (numpy's integers too), float or str, handed to `put`.
template <class Put>
void scalar(const py::handle& v, const std::string& path, Put&& put) {
  if (py::isinstance<py::bool_>(v))
    put(py::cast<bool>(v));
  else if (py::isinstance<py::str>(v))
    put(py::cast<std::string>(v));
  else if (py::isinstance<py::float_>(v))
    put(py::cast<double>(v));
  else if (py::hasattr(v, "__index__"))
    put(py::cast<long long>(v.attr("__index__")()));
  else if (py::hasattr(v, "__float__"))
    put(py::cast<double>(py::float_(py::reinterpret_borrow<py::object>(v))));
  else
    throw InvalidInput("config dict: " + path + ": a " +
                       py::cast<std::string>(py::type::of(v).attr("__name__")) +
                       " is not a TOML value (bool, int, float, str, a list of them or a dict)");
}

toml::table toTable(const py::dict& d, const std::string& prefix) {
  toml::table t;
  for (const auto& [k, v] : d) {
    if (!py::isinstance<py::str>(k))
      throw InvalidInput("config dict: " + prefix + "keys must be strings");
    const std::string key = py::cast<std::string>(k), path = prefix + key;
    if (py::isinstance<py::dict>(v)) {
      t.insert(key, toTable(py::reinterpret_borrow<py::dict>(v), path + "."));
    } else if (py::isinstance<py::str>(v) || !py::hasattr(v, "__iter__")) {
      scalar(v, path, [&](auto x) { t.insert(key, x); });
    } else {  // a list, a tuple or a 1-D array
      toml::array a;
      for (const py::handle e : v) scalar(e, path, [&](auto x) { a.push_back(x); });
      t.insert(key, std::move(a));
    }
  }
  return t;
}

}  // namespace

ScenarioConfig toConfig(const py::object& source) {
  if (source.is_none()) return defaultScenario();
  if (py::isinstance<py::dict>(source)) {
    std::ostringstream toml;
    toml << toTable(py::reinterpret_borrow<py::dict>(source), "");
    return parseScenario(toml.str(), "config dict");
  }
  if (py::isinstance<py::str>(source) || py::hasattr(source, "__fspath__"))
    return loadScenario(py::cast<std::string>(py::module_::import("os").attr("fspath")(source)));
  throw InvalidInput("config: expected None, a TOML path or a dict (got " +
                     py::cast<std::string>(py::str(py::type::of(source).attr("__name__"))) + ")");
}

py::object toPython(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

py::array_t<double> rowsArray(const std::vector<const std::vector<double>*>& rows, int cols) {
  py::array_t<double> a({static_cast<py::ssize_t>(rows.size()), static_cast<py::ssize_t>(cols)});
  auto w = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (int k = 0; k < cols; ++k) w(static_cast<py::ssize_t>(i), k) = (*rows[i])[k];
  return a;
}

py::dict trajectoryDict(const RunResult& r, bool tube, int nx, int nu) {
  std::vector<double> t;
  std::vector<const std::vector<double>*> x, u, q, Qd;
  for (const TrajectoryRow& row : r.rows) {
    t.push_back(row.t);
    x.push_back(&row.x);
    u.push_back(&row.u);
    q.push_back(&row.q);
    Qd.push_back(&row.Qdiag);
  }
  py::dict d;
  d["t"] = py::array_t<double>(static_cast<py::ssize_t>(t.size()), t.data());
  d["x"] = rowsArray(x, nx);
  d["u"] = rowsArray(u, nu);
  if (tube) {
    d["q"] = rowsArray(q, nx);
    d["Qdiag"] = rowsArray(Qd, nx);
  }
  return d;
}

py::dict tubeRowsDict(const std::vector<TubeRow>& rows, int nx) {
  std::vector<double> t;
  std::vector<int> sample;
  std::vector<const std::vector<double>*> q, Qd;
  for (const TubeRow& row : rows) {
    t.push_back(row.t);
    sample.push_back(row.sample);
    q.push_back(&row.q);
    Qd.push_back(&row.Qdiag);
  }
  py::dict d;
  d["sample"] = py::array_t<int>(static_cast<py::ssize_t>(sample.size()), sample.data());
  d["t"] = py::array_t<double>(static_cast<py::ssize_t>(t.size()), t.data());
  d["q"] = rowsArray(q, nx);
  d["Qdiag"] = rowsArray(Qd, nx);
  return d;
}

}  // namespace tubempc::python
