// The shard writer's speed and bytes ratio on real rendered frames (raygate::Renderer,
// the oracle's trajectories through hard-mode episodes, as `raygate generate` records). Prints the figures docs/dataset.md quotes;
// asserts what holds on any machine: at most 30% of raw bytes on disk, and the raster
// deflate encoder several times faster per core than libdeflate level 1 (both in CPU time).
// More frames or threads: RAYGATE_WRITE_BENCH_FRAMES=6000 RAYGATE_WRITE_BENCH_THREADS=2.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "dataset/write_bench.hpp"
#include "generator/episode.hpp"
#include "generator/renderer.hpp"
#include "generator/world.hpp"
#include "oracle/oracle.hpp"

namespace raygate {
namespace {

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v ? std::max(1, std::atoi(v)) : fallback;
}

// Every state of oracle episodes in hard mode, as the generator records them.
std::vector<uint8_t> rendered_frames(int count, const EnvConfig& config) {
  const Renderer renderer(config);
  const Oracle oracle(config);
  std::vector<uint8_t> frames(size_t(count) * renderer.frame_bytes());
  Episode episode;
  AgentState state;
  state.outcome = Outcome::Timeout;  // start a new episode first
  for (int i = 0, e = 0; i < count; ++i) {
    if (state.done()) {
      episode = make_episode(config, Mode::Hard, Split::Train, 1000 + uint64_t(e++));
      state = initial_state(episode);
    }
    renderer.render(episode, state.pose, frames.data() + size_t(i) * renderer.frame_bytes());
    step(config, episode, state, oracle.action(episode, state));
  }
  return frames;
}

TEST(WriteBench, RealFramesCompressFastAndSmall) {
  const EnvConfig config;
  const auto frames = rendered_frames(env_int("RAYGATE_WRITE_BENCH_FRAMES", 600), config);
  dataset::WriteBenchOptions o;
  o.threads = env_int("RAYGATE_WRITE_BENCH_THREADS", 2);
  const auto r = dataset::run_write_bench(frames, config.height, config.width, o);
  std::printf("%s%s\n", r.to_text().c_str(), r.to_json().dump().c_str());
  EXPECT_LE(r.disk_ratio, 0.30);
  EXPECT_LE(r.compress_ratio, 0.30);
#if defined(__SANITIZE_ADDRESS__)
  // Under scripts/sanitize.sh our encoder is instrumented and the system libdeflate is
  // not: the speed ratio says nothing there.
  std::printf("sanitizer build: speed ratio not checked\n");
#else
  EXPECT_GT(r.compress_mb_per_s_per_core, 1.5 * r.libdeflate_mb_per_s_per_core);
#endif
  EXPECT_EQ(r.frames, frames.size() / (size_t(config.height) * config.width * 3));
}

}  // namespace
}  // namespace raygate
