// libFuzzer: the training options a checkpoint stores (attribute train_config), which
// `raygate train --resume` reads back with TrainOptions::from_json. Errors must be
// std::invalid_argument; accepted options must survive a round trip through to_json.
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "train/trainer.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const raygate::train::TrainOptions o = raygate::train::TrainOptions::from_json(text);
    const raygate::train::TrainOptions again = raygate::train::TrainOptions::from_json(o.to_json());
    if (again.to_json() != o.to_json()) std::abort();
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
