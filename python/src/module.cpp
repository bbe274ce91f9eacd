// The tubempc Python module's compiled part (_tubempc); python/tubempc/__init__.py is its
// front (docs/python.md). Bad input raises ValueError with the library's message.
#include <pybind11/pybind11.h>

#include "bindings.hpp"
#include "tubempc/core/error.hpp"

PYBIND11_MODULE(_tubempc, m) {
  namespace py = pybind11;
  m.doc() = "tubempc: real-time robust nonlinear MPC with ellipsoidal tubes (compiled part)";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const tubempc::InvalidInput& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  tubempc::python::bindConfig(m);
  tubempc::python::bindRun(m);
  tubempc::python::bindController(m);
  tubempc::python::bindChecks(m);
}
