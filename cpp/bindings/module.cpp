#include "bindings.hpp"

PYBIND11_MODULE(_core, m) {
  m.doc() = "offroad's compiled core: grid graph, value iteration, route metrics and terrain surfaces (C++17, Eigen).";
  offroad::python::bind_info(m);
  offroad::python::bind_route(m);
  offroad::python::bind_surface(m);
}
