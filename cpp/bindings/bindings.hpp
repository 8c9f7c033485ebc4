#pragma once
// One binding function per area of the library; module.cpp calls them all.

#include <pybind11/pybind11.h>

namespace offroad::python {
void bind_info(pybind11::module_& m);
void bind_route(pybind11::module_& m);
void bind_replan(pybind11::module_& m);
void bind_local_path(pybind11::module_& m);
void bind_surface(pybind11::module_& m);
void bind_simulation(pybind11::module_& m);
void bind_join(pybind11::module_& m);
}  // namespace offroad::python
