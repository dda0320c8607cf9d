// libFuzzer: the experiment preset (`raygate table --config FILE`): ExperimentConfig::from_json
// on any JSON. Errors must be exceptions with a one-line message (main prints it); an accepted preset
// must validate and survive a round trip through to_json unchanged.
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "eval/table.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  try {
    const raygate::eval::ExperimentConfig c = raygate::eval::ExperimentConfig::from_json(j);
    c.validate();
    const auto again = raygate::eval::ExperimentConfig::from_json(c.to_json());
    if (again.to_json() != c.to_json()) std::abort();
  } catch (const std::exception& e) {
    // The command line prints what() as its one error line: it must be one, non-empty line.
    if (!*e.what() || std::strchr(e.what(), '\n')) std::abort();
  }
  return 0;
}
