#pragma once
// Real frames for the writer benchmarks: every state of oracle episodes in hard mode,
// rendered as `raygate generate` records them.
#include <cstdint>
#include <vector>

#include "generator/config.hpp"

namespace raygate::bench {

// `count` frames, uint8 HWC, back to back.
std::vector<uint8_t> oracle_frames(int count, const EnvConfig& config);

}  // namespace raygate::bench
