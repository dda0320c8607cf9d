#pragma once
// Peak memory of `raygate train` against dataset size: the same training run on 1 shard
// and on several, each in its own child process, whose peak resident set size (getrusage
// through wait4) is compared. Streaming keeps it nearly flat; loading every frame would grow
// it by the raw frame bytes (height * width * 3 per state).
#include <cstdint>
#include <string>
#include <vector>

namespace raygate::bench {

// A learnable stand-in for demonstrations, written with the dataset library: each frame is
// noise with a bright vertical bar whose third (left, right, centre) is the oracle action
// (turn left, turn right, forward); instructions are train-split ones of the catalog.
struct SyntheticDataOptions {
  int episodes = 8;          // per shard
  int steps_per_episode = 8;
  int height = 36, width = 52;
  uint64_t seed = 1;         // episode seeds and pixels
};
// Writes `<dir>/<name>.h5` and returns its path.
std::string write_synthetic_shard(const std::string& dir, const std::string& name,
                                  const SyntheticDataOptions& options);

struct TrainMemoryOptions {
  std::string raygate;            // the raygate binary to run (default: this process's own)
  std::string work_dir;           // where datasets and checkpoints go (default: a temp folder)
  std::vector<int> shard_counts = {1, 4};
  SyntheticDataOptions data{64, 8, 168, 300, 1};  // per shard: 512 states, 77 MB of raw frames
  std::string model = "ga";
  int batch = 32;
  int epochs = 1;
  int threads = 0;  // 0: all cores
  bool keep = false;  // keep work_dir
};

struct TrainMemoryRun {
  int shards = 0;
  size_t states = 0;
  double raw_frame_mb = 0;  // bytes of all frames as uint8, what loading them all would take
  double max_rss_mb = 0;    // the child's peak resident set size
  double seconds = 0;
};

struct TrainMemoryReport {
  std::vector<TrainMemoryRun> runs;
  // Peak RSS growth from the smallest to the largest run per MB of added raw frames
  // (about 0 when streaming; >= 1 when every frame is held).
  double growth_per_raw_mb = 0;
  std::string command;  // the train command line of the last run, for the record
};

// Throws std::runtime_error when a child fails (naming its command line).
TrainMemoryReport run_train_memory_bench(const TrainMemoryOptions& options);
std::string to_json(const TrainMemoryReport& report);
std::string to_text(const TrainMemoryReport& report);

}  // namespace raygate::bench
