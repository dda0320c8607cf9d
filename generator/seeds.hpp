#pragma once
// Seed streams. An episode seed carries its stream in its top byte, so maps generated for
// training, for multitask evaluation and for zero-shot evaluation can never share a seed:
//   seed = stream << 56 | run_seed << 24 | index      (run_seed < 2^32, index < 2^24)
#include <cstdint>
#include <string>

namespace raygate {

enum class SeedStream : uint8_t { Train = 1, MtEval = 2, ZslEval = 3 };

inline constexpr uint64_t kMaxEpisodesPerRun = uint64_t{1} << 24;

// Throws std::invalid_argument when index >= kMaxEpisodesPerRun or run_seed >= 2^32.
uint64_t episode_seed(SeedStream stream, uint64_t run_seed, uint64_t index);
// An episode seed taken apart: episode_seed(p.stream, p.run_seed, p.index) == seed.
struct EpisodeSeedParts {
  SeedStream stream;
  uint64_t run_seed, index;
};
// Throws std::invalid_argument for a seed of no stream.
EpisodeSeedParts episode_seed_parts(uint64_t seed);
const char* to_string(SeedStream s);

}  // namespace raygate
