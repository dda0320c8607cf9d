// Argument parsing for the bindings: the project's own parsers, their errors as ValueError.
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "python/src/bindings.hpp"

namespace raygate::python {

Mode mode_of(const std::string& s) { return as_value_error([&] { return parse_mode(s); }); }
Split split_of(const std::string& s) { return as_value_error([&] { return parse_split(s); }); }
OracleVariant oracle_of(const std::string& s) { return as_value_error([&] { return parse_oracle_variant(s); }); }

SeedStream stream_of_name(const std::string& s) {
  for (SeedStream x : {SeedStream::Train, SeedStream::MtEval, SeedStream::ZslEval})
    if (s == to_string(x)) return x;
  throw std::invalid_argument("unknown seed stream '" + s + "' (expected train, mt-eval or zsl-eval)");
}

EnvConfig env_config_of(const std::string& json_text) {
  return as_value_error([&] {
    try {
      return EnvConfig::from_json(nlohmann::json::parse(json_text));
    } catch (const nlohmann::json::exception& e) {
      throw std::invalid_argument(std::string("config: ") + e.what());
    }
  });
}

}  // namespace raygate::python
