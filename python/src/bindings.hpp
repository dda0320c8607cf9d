#pragma once
// The parts of raygate._core, each bound in its own file, and the argument parsing they
// share: every bad argument is a std::invalid_argument, so Python sees one-line ValueErrors.
#include <stdexcept>
#include <string>

#include <pybind11/pybind11.h>

#include "generator/catalog.hpp"
#include "generator/config.hpp"
#include "generator/episode.hpp"
#include "generator/seeds.hpp"
#include "oracle/oracle.hpp"

namespace raygate::python {

namespace py = pybind11;

void bind_env(py::module_& m);      // env_binding.cpp
void bind_vec_env(py::module_& m);  // vec_env_binding.cpp
void bind_catalog(py::module_& m);  // catalog_binding.cpp
void bind_checkpoint(py::module_& m);  // checkpoint_binding.cpp

// Runs parse(); the project's runtime errors (a bad name, file or size) become
// std::invalid_argument, so Python sees them as ValueError.
template <class F>
auto as_value_error(F&& parse) {
  try {
    return parse();
  } catch (const std::invalid_argument&) {
    throw;
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(e.what());
  }
}

Mode mode_of(const std::string& s);
Split split_of(const std::string& s);
OracleVariant oracle_of(const std::string& s);
SeedStream stream_of_name(const std::string& s);  // "train" | "mt-eval" | "zsl-eval"
// An EnvConfig from JSON text (keys of generator/config.hpp; missing keys keep defaults).
EnvConfig env_config_of(const std::string& json_text);

}  // namespace raygate::python
