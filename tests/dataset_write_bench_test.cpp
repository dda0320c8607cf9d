// The shard writer's speed and bytes ratio on real rendered frames (raygate::Renderer,
// the oracle's trajectories through hard-mode episodes, as `raygate generate` records). Prints the figures docs/dataset.md quotes;
// asserts what holds on any machine: at most 30% of raw bytes on disk. Speed is the
// benchmark's business: `raygate bench write` prints it beside libdeflate level 1.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "bench/oracle_frames.hpp"
#include "bench/write_bench.hpp"

namespace raygate {
namespace {

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v ? std::max(1, std::atoi(v)) : fallback;
}

TEST(WriteBench, RealFramesTakeAtMostThirtyPercentOnDisk) {
  const EnvConfig config;
  const auto frames = bench::oracle_frames(env_int("RAYGATE_WRITE_BENCH_FRAMES", 600), config);
  bench::WriteBenchOptions o;
  o.threads = env_int("RAYGATE_WRITE_BENCH_THREADS", 2);
  const auto r = bench::run_write_bench(frames, config.height, config.width, o);
  std::printf("%s%s\n", r.to_text().c_str(), r.to_json().dump().c_str());
  EXPECT_LE(r.disk_ratio, 0.30);
  EXPECT_LE(r.compress_ratio, 0.30);
  EXPECT_EQ(r.frames, frames.size() / (size_t(config.height) * config.width * 3));
}

}  // namespace
}  // namespace raygate
