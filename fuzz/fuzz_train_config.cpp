// libFuzzer: the training options a checkpoint stores (attribute train_config), which
// `raygate train --resume` reads back with TrainOptions::from_json. Errors must be
// exceptions with a one-line message (main prints it); accepted options must survive a
// round trip through to_json.
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

#include "train/trainer.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const raygate::train::TrainOptions o = raygate::train::TrainOptions::from_json(text);
    const raygate::train::TrainOptions again = raygate::train::TrainOptions::from_json(o.to_json());
    if (again.to_json() != o.to_json()) std::abort();
  } catch (const std::exception& e) {
    // The command line prints what() as its one error line: it must be one, non-empty line.
    if (!*e.what() || std::strchr(e.what(), '\n')) std::abort();
  }
  return 0;
}
