#pragma once
// `raygate bench generate`: end-to-end recorded frames/s of oracle demonstrations written to
// a real shard in a temporary folder, bytes on disk as a share of the raw frames, and where
// the time goes: the same episodes rolled out and rendered without writing (render +
// oracle), then also compressed (as generate does, in the rendering threads), and the
// writer's share of the end-to-end run (add_episode, commit).
#include <cstdint>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "generator/episode.hpp"

namespace raygate::bench {

struct GenerateBenchOptions {
  uint64_t episodes = 1000;
  int threads = 0;  // 0: all cores
  Mode mode = Mode::Hard;
  std::string oracle = "direct";
  int width = 300, height = 168;
};

struct GenerateBenchResult {
  int threads = 0;
  std::string mode, oracle;
  int width = 0, height = 0;
  uint64_t episodes = 0, frames = 0;
  double seconds = 0, frames_per_second = 0;  // end to end: rollouts, render, oracle, compress, write, commit
  double seconds_writing = 0;  // in ShardWriter::add_episode, in a rollout thread (overlaps rendering)
  double seconds_commit = 0;   // of `seconds`: ShardWriter::commit at the end
  double render_frames_per_second = 0;    // the rollouts alone (render + oracle), nothing written
  double compress_frames_per_second = 0;  // rollouts + compression, nothing written
  // Process CPU time (all threads, user + system) per recorded frame: holds on a busy
  // machine, where wall-clock rates only show the share of the cores this process got.
  double cpu_us_per_frame = 0;            // end to end
  double render_cpu_us_per_frame = 0;     // render + oracle
  double compress_cpu_us_per_frame = 0;   // render + oracle + compress
  uint64_t bytes_on_disk = 0, raw_bytes = 0;
  double disk_share = 0;  // bytes_on_disk / raw_bytes (raw = frames * height * width * 3)

  nlohmann::json to_json() const;
  std::string to_text() const;
};

GenerateBenchResult run_generate_bench(const GenerateBenchOptions& options);

}  // namespace raygate::bench
