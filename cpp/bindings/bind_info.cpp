#include "bindings.hpp"

#include "offroad/build_info.hpp"
#include "offroad/errors.hpp"

namespace py = pybind11;

namespace offroad::python {

void bind_info(py::module_& m) {
  m.attr("__version__") = offroad::version();
  m.def("sundials_version", &offroad::sundials_version,
        "Version of the SUNDIALS library offroad was built and linked against (creates and frees a SUNContext).");
  m.def("eigen_version", &offroad::eigen_version, "Version of Eigen offroad was compiled with.");
  auto& error = py::register_exception<offroad::Error>(m, "OffroadError", PyExc_ValueError);
  error.attr("__doc__") =
      "A domain failure (a ValueError): well-formed input the method cannot serve, e.g. the paper's weight "
      "rule giving a negative weight.";
}

}  // namespace offroad::python
