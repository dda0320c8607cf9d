#include "generator/seeds.hpp"

#include <stdexcept>

namespace raygate {

uint64_t episode_seed(SeedStream stream, uint64_t run_seed, uint64_t index) {
  if (run_seed >> 32) throw std::invalid_argument("seed must be below 2^32, got " + std::to_string(run_seed));
  if (index >= kMaxEpisodesPerRun)
    throw std::invalid_argument("at most 2^24 episodes per run and seed, got index " + std::to_string(index));
  return (uint64_t(stream) << 56) | (run_seed << 24) | index;
}

EpisodeSeedParts episode_seed_parts(uint64_t seed) {
  const auto s = static_cast<uint8_t>(seed >> 56);
  if (s < 1 || s > 3) throw std::invalid_argument("seed " + std::to_string(seed) + " belongs to no stream");
  return {static_cast<SeedStream>(s), (seed >> 24) & 0xFFFFFFFFu, seed & (kMaxEpisodesPerRun - 1)};
}

const char* to_string(SeedStream s) {
  switch (s) {
    case SeedStream::Train: return "train";
    case SeedStream::MtEval: return "mt-eval";
    case SeedStream::ZslEval: return "zsl-eval";
  }
  return "?";
}

}  // namespace raygate
