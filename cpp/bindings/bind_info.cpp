#include "bindings.hpp"

#include "offroad/build_info.hpp"
#include "offroad/errors.hpp"
#include "offroad/threads.hpp"

namespace py = pybind11;

namespace offroad::python {

void bind_info(py::module_& m) {
  m.attr("__version__") = offroad::version();
  m.def("sundials_version", &offroad::sundials_version,
        "Version of the SUNDIALS library offroad was built and linked against (creates and frees a SUNContext).");
  m.def("eigen_version", &offroad::eigen_version, "Version of Eigen offroad was compiled with.");
  m.def("max_threads", &offroad::max_threads,
        "The most threads a solve may use (OFFROAD_THREADS, else OMP_NUM_THREADS, else the hardware's; at most "
        "the hardware's).");
  m.def("set_max_threads", &offroad::set_max_threads, py::arg("n"),
        "Sets the most threads a solve may use (n >= 1), or back to the environment's default with n = 0.");
  auto& error = py::register_exception<offroad::Error>(m, "OffroadError", PyExc_ValueError);
  error.attr("__doc__") =
      "A domain failure (a ValueError): well-formed input the method cannot serve, e.g. the paper's weight "
      "rule giving a negative weight.";
}

}  // namespace offroad::python
