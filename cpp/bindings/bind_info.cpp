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
  m.def("simd_level", &offroad::simd_level,
        "The vector kernels value iteration runs: 'avx512', 'avx2' or 'portable' (the widest this CPU runs, "
        "unless OFFROAD_SIMD or set_kernels names a narrower one; every level gives the same values bit for bit).");
  m.def("simd_supported", &offroad::simd_supported, "The widest vector kernels this CPU runs.");
  m.def("set_kernels", &offroad::set_kernels, py::arg("simd") = "", py::arg("dense_rows") = 0,
        "For tests and benchmarks: the vector kernels of the solves that follow ('portable', 'avx2', 'avx512'; "
        "'' for the environment's choice), and how many marked cells make a tile row be updated whole in "
        "vector lanes (1 to 65, 65 never; 0 for the default).");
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
