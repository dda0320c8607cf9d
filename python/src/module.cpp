// raygate._core: the C++ world, oracle and renderer for the Python package raygate.
#include "python/src/bindings.hpp"

PYBIND11_MODULE(_core, m) {
  m.doc() = "raygate's C++ core (use the package raygate, not this module)";
  m.attr("__version__") = RAYGATE_VERSION;
  raygate::python::bind_catalog(m);
  raygate::python::bind_env(m);
  raygate::python::bind_vec_env(m);
  raygate::python::bind_checkpoint(m);
}
