#pragma once
// Shared by the dataset_*_test suites: made-up records and frames, a scratch folder, and
// writing a whole shard in one call.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "dataset/shard.hpp"
#include "dataset/synthetic_frames.hpp"
#include "tests/scratch_test.hpp"

namespace raygate::dataset::testing {

using ::raygate::ScratchDir;  // tests/scratch_test.hpp

struct ShardContent {
  ShardMeta meta;
  std::vector<EpisodeRecord> episodes;
  std::vector<std::vector<StepRecord>> steps;  // per episode
  std::vector<std::vector<uint8_t>> frames;     // per episode, length * H * W * 3

  size_t num_steps() const {
    size_t n = 0;
    for (const auto& s : steps) n += s.size();
    return n;
  }
};

inline const std::vector<std::string>& test_vocabulary() {
  static const std::vector<std::string> words{"go", "to", "the", "red", "blue", "green", "torch", "pillar", "armor"};
  return words;
}

// Made-up but valid episodes: lengths 1..max_length, all fields set from `seed`.
inline ShardContent make_content(int episodes, uint64_t seed, int height = 42, int width = 75, int max_length = 12) {
  std::mt19937_64 rng(seed);
  ShardContent c;
  c.meta.config_json = R"({"mode":"easy","seed":)" + std::to_string(seed) + "}";
  c.meta.tool_version = "test";
  c.meta.height = height;
  c.meta.width = width;
  c.meta.vocabulary = test_vocabulary();
  const char* modes[] = {"easy", "medium", "hard"};
  const char* outcomes[] = {"success", "wrong_object", "timeout"};
  uint64_t view = seed * 1000;
  for (int i = 0; i < episodes; ++i) {
    EpisodeRecord e;
    e.seed = rng();
    e.mode = modes[rng() % 3];
    e.split = rng() % 4 ? "train" : "test";
    e.instruction_id = int32_t(rng() % 70);
    const int ntok = 4 + int(rng() % 3);
    for (int k = 0; k < ntok; ++k) e.tokens.push_back(int32_t(rng() % test_vocabulary().size()));
    e.instruction = "Go to the thing number " + std::to_string(e.instruction_id);
    for (int k = 0; k < kObjectsPerEpisode; ++k)
      e.objects[k] = {int32_t(rng() % 18), float(rng() % 384) + 0.25f, float(rng() % 384) + 0.5f};
    e.target_slot = int32_t(rng() % kObjectsPerEpisode);
    e.target_object = e.objects[e.target_slot].object_id;
    e.agent_x = 128;
    e.agent_y = 192.5f;
    e.agent_heading = float(rng() % 4) * 1.5707964f;
    e.outcome = outcomes[rng() % 3];
    e.length = 1 + int32_t(rng() % max_length);
    e.round = int32_t(rng() % 3);
    e.beta = float(rng() % 5) / 4;
    std::vector<StepRecord> steps(e.length);
    std::vector<uint8_t> frames(size_t(e.length) * height * width * 3);
    for (int k = 0; k < e.length; ++k) {
      steps[k].oracle_action = uint8_t(rng() % 3);
      steps[k].action = uint8_t(rng() % 3);
      steps[k].actor = uint8_t(rng() % 2);
      steps[k].step = uint16_t(k);
      synthetic_frame(frames.data() + size_t(k) * height * width * 3, height, width, view++);
    }
    c.episodes.push_back(e);
    c.steps.push_back(steps);
    c.frames.push_back(std::move(frames));
  }
  return c;
}

inline void write_shard(const std::string& path, const ShardContent& c, int threads = 1) {
  ShardWriter w(path, c.meta, threads);
  for (size_t i = 0; i < c.episodes.size(); ++i) w.add_episode(c.episodes[i], c.steps[i], c.frames[i].data());
  w.commit();
}

inline std::vector<uint8_t> file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

inline void put_file_bytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

}  // namespace raygate::dataset::testing
