#pragma once
// The shard writer's speed on given frames: compression MB/s per core (CPU time of one
// thread, so it holds on a busy machine), the same for libdeflate level 1 as a reference,
// and a whole shard written with N threads (parallel compression, direct chunk writes,
// commit with its fsync and verification) in frames/s, plus the bytes ratio on disk.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace raygate::bench {

struct WriteBenchOptions {
  int threads = 1;
  int episode_length = 25;  // frames are grouped into episodes of this many steps
  std::string dir = "/tmp"; // a scratch folder is made inside and removed
  int reference_frames = 200;  // frames compressed with libdeflate level 1 for comparison
};

struct WriteBenchResult {
  int threads = 0, height = 0, width = 0;
  uint64_t frames = 0;
  // One core, CPU time: compress_frame as the writer uses it (FrameCoding::Auto), the
  // dynamic codes alone, and libdeflate level 1 on the same frames, for reference.
  double compress_us_per_frame = 0, compress_mb_per_s_per_core = 0, compress_ratio = 0;
  double dynamic_mb_per_s_per_core = 0, dynamic_ratio = 0;
  double libdeflate_mb_per_s_per_core = 0, libdeflate_ratio = 0;
  double lower_bound_mb_per_s = 0;  // memcpy of the frames on one core: the memory's pace
  // A whole shard with `threads` threads, wall clock.
  double shard_seconds = 0, shard_frames_per_s = 0;
  double seconds_compress = 0, seconds_add = 0, seconds_commit = 0;  // parts of shard_seconds
  double cpu_us_per_frame = 0;  // process CPU time of the shard write per frame
  uint64_t bytes_on_disk = 0;
  double disk_ratio = 0;  // file size / raw frame bytes

  nlohmann::json to_json() const;
  std::string to_text() const;
};

// frames: count x height x width x 3 bytes (HWC), count >= 1.
WriteBenchResult run_write_bench(const std::vector<uint8_t>& frames, int height, int width,
                                 const WriteBenchOptions& options = {});

}  // namespace raygate::bench
