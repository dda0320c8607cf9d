// libFuzzer: the environment config (`--config FILE`), as app/env_flags.hpp reads it:
// nlohmann::json::parse then EnvConfig::from_json. Errors must be exceptions with a one-line
// message (main prints it as the error line); an accepted config must be valid and survive
// a round trip through to_json unchanged.
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "generator/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  try {
    const raygate::EnvConfig c = raygate::EnvConfig::from_json(j);
    c.validate();
    const raygate::EnvConfig again = raygate::EnvConfig::from_json(c.to_json());
    if (again.to_json() != c.to_json()) std::abort();  // the stored config must read back the same
  } catch (const std::exception& e) {
    // The command line prints what() as its one error line: it must be one, non-empty line.
    if (!*e.what() || std::strchr(e.what(), '\n')) std::abort();
  }
  return 0;
}
