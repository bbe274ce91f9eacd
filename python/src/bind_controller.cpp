// Controller: the certainty-equivalent or tube controller of a scenario, stepped from Python
// (sim/scenario_controller.hpp). The GIL is released while a sample computes.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>

#include "bindings.hpp"
#include "convert.hpp"
#include "tubempc/compose/dispatch.hpp"
#include "tubempc/core/error.hpp"
#include "tubempc/sim/scenario_controller.hpp"

namespace tubempc::python {

namespace {

py::dict gridDict(const TubeGrid& g, int nx, int nu) {
  const auto n = static_cast<py::ssize_t>(g.t.size());
  py::array_t<double> Q({n, static_cast<py::ssize_t>(nx), static_cast<py::ssize_t>(nx)});
  auto w = Q.mutable_unchecked<3>();
  for (py::ssize_t s = 0; s < n; ++s)
    for (int i = 0; i < nx; ++i)
      for (int j = 0; j < nx; ++j) w(s, i, j) = g.Q[static_cast<std::size_t>(s)](i, j);
  py::dict d;
  d["t"] = py::array_t<double>(n, g.t.data());
  d["q"] = MatXX(g.q.rows() ? g.q : MatXX(0, nx));
  d["u"] = MatXX(g.ux.rows() ? g.ux : MatXX(0, nu));
  d["Q"] = Q;
  d["tail_start"] = g.tailStart;
  d["endless"] = g.endless;
  return d;
}

}  // namespace

void bindController(py::module_& m) {
  py::class_<ScenarioController>(m, "Controller", R"doc(
A controller of a scenario, built and started from task.x0 as `tubempc run` builds it.
kind: "ce" (certainty-equivalent MPC) or "tube" (tube MPC); config: None (the embedded
default), a TOML path or a dict of TOML tables.)doc")
      .def(py::init([](const std::string& kind, const py::object& config) {
             const ScenarioConfig cfg = toConfig(config);
             py::gil_scoped_release release;
             return makeController(cfg, kind);
           }),
           py::arg("kind"), py::arg("config") = py::none())
      .def_property_readonly("kind",
                             [](const ScenarioController& c) { return c.isTube() ? "tube" : "ce"; })
      .def_property_readonly("nx", &ScenarioController::nx)
      .def_property_readonly("nu", &ScenarioController::nu)
      .def(
          "prepare",
          [](ScenarioController& c) {
            py::gil_scoped_release release;
            return std::string(to_string(c.prepare()));
          },
          "The preparation phase of the next sample (no measurement needed); optional.")
      .def(
          "update",
          [](ScenarioController& c, const VecX& x, double t) {
            py::gil_scoped_release release;
            return c.update(t, x);
          },
          py::arg("x"), py::arg("t") = 0.0,
          "One MPC sample from measurement x at time t; returns what happened ('ok', "
          "'published', ...). A published tube takes over at t + tube.delay.")
      .def(
          "input", [](ScenarioController& c, const VecX& x, double t) { return c.input(t, x); },
          py::arg("x"), py::arg("t") = 0.0,
          "The input at (t, x): CE the plan's first control, tube the boundary feedback law "
          "mu(t, x) of the active tube (microseconds from Python).")
      .def(
          "feedback",
          [](ScenarioController& c, const VecX& x, double t) {
            {
              py::gil_scoped_release release;
              c.update(t, x);
            }
            return c.input(t, x);
          },
          py::arg("x"), py::arg("t") = 0.0, "update(x, t), then input(x, t).")
      .def_property_readonly("rti_status",
                             [](const ScenarioController& c) { return to_string(c.rtiStatus()); })
      .def(
          "tube",
          [](const ScenarioController& c, bool published) {
            if (!c.isTube())
              throw InvalidInput("tube(): a certainty-equivalent controller has none");
            return gridDict(c.tube(published), c.nx(), c.nu());
          },
          py::arg("published") = false,
          "The active tube (published=True: the last one published) on its grid: t, q, Q, u "
          "(the centre input), tail_start, endless.")
      .def(
          "tube_at",
          [](const ScenarioController& c, double t, bool published) {
            if (!c.isTube())
              throw InvalidInput("tube_at(): a certainty-equivalent controller has none");
            VecX q;
            MatXX Q;
            c.tubeAt(t, published, q, Q);
            return py::make_tuple(q, Q);
          },
          py::arg("t"), py::arg("published") = false,
          "(q, Q) of the active (or last published) tube at t, interpolated as the law is.");
}

}  // namespace tubempc::python
