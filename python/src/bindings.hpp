// The parts of the module (module.cpp calls each): one file per group of the Python API.
#pragma once
#include <pybind11/pybind11.h>

namespace tubempc::python {

void bindConfig(pybind11::module_& m);      // models(), config()
void bindRun(pybind11::module_& m);         // run(), run_partial(), merge()
void bindController(pybind11::module_& m);  // Controller
void bindChecks(pybind11::module_& m);      // tube_check(), invariant_set()

}  // namespace tubempc::python
