#include "bindings.hpp"

PYBIND11_MODULE(_core, m) {
  m.doc() = "offroad's compiled core: grid graph, value iteration, incremental replanning, route metrics, terrain surfaces, fillet paths, trajectories, Reeds-Shepp curves and the hybrid-A* join search (C++17, Eigen).";
  offroad::python::bind_info(m);
  offroad::python::bind_route(m);
  offroad::python::bind_replan(m);
  offroad::python::bind_surface(m);
  offroad::python::bind_local_path(m);
  offroad::python::bind_simulation(m);
  offroad::python::bind_join(m);
  offroad::python::bind_tiled(m);
}
