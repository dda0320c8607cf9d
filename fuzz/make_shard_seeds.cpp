// Seeds for fuzz_shard_reader: small valid shards (a few episodes of tiny synthetic
// frames) written with the real ShardWriter, so the fuzzer starts from the real layout.
// Usage: make_shard_seeds DIR
#include <cstdio>
#include <string>
#include <vector>

#include "dataset/shard.hpp"
#include "dataset/synthetic_frames.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_shard_seeds DIR\n");
    return 2;
  }
  using namespace raygate::dataset;
  const std::string dir = argv[1];
  int written = 0;
  for (int variant = 0; variant < 3; ++variant) {
    const int height = 12 + 4 * variant, width = 16 + 4 * variant, episodes = 1 + variant;
    ShardMeta meta;
    meta.config_json = R"({"seed":)" + std::to_string(variant) + "}";
    meta.tool_version = "fuzz-seed";
    meta.height = height;
    meta.width = width;
    if (variant == 2) meta.vocabulary = {"Go", "to", "the", "red", "torch"};
    const std::string path = dir + "/seed-" + std::to_string(variant) + ".h5";
    std::remove(path.c_str());
    ShardWriter w(path, meta, 1);
    uint64_t view = 0;
    for (int e = 0; e < episodes; ++e) {
      EpisodeRecord r;
      r.seed = 1000 + e;
      r.mode = "easy";
      r.split = e % 2 ? "test" : "train";
      r.instruction_id = e;
      r.instruction = "Go to the red torch";
      r.tokens = {0, 1, 2, 3, 4};
      for (int k = 0; k < kObjectsPerEpisode; ++k) r.objects[k] = {k, 64.0f * k + 10, 200.0f};
      r.target_slot = 1;
      r.target_object = 1;
      r.agent_x = 128;
      r.agent_y = 192;
      r.outcome = "success";
      r.length = 2 + e;
      std::vector<StepRecord> steps(r.length);
      std::vector<uint8_t> frames(size_t(r.length) * height * width * 3);
      for (int k = 0; k < r.length; ++k) {
        steps[k].oracle_action = uint8_t(k % 3);
        steps[k].action = uint8_t(k % 3);
        steps[k].step = uint16_t(k);
        synthetic_frame(frames.data() + size_t(k) * height * width * 3, height, width, view++);
      }
      w.add_episode(r, steps, frames.data());
    }
    w.commit();
    ++written;
  }
  std::printf("wrote %d seed shards into %s\n", written, dir.c_str());
  return 0;
}
