#pragma once
// `raygate bench scale`: what MPI buys on this machine. The same generation and the same
// training epoch run as one process of `ranks` threads and as `ranks` MPI processes of one
// thread each (`mpirun -np ranks raygate ...`, children of this process); the figures are
// their rates, the parallel efficiency (many / one) and, for training, the allreduce's time
// per step and share of the epoch.
#include <cstdint>
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace raygate::bench {

struct ScaleBenchOptions {
  std::string binary;                 // the raygate binary the runs use
  int ranks = 2;                      // MPI processes, against one process of as many threads
  uint64_t generate_episodes = 3000;  // hard episodes, full-size frames (about 10 s: process start is small beside it)
  uint64_t train_episodes = 100;      // easy episodes trained on for one epoch
  int batch = 32;                     // the global batch
};

// One run: wall time (generation, process start included) or the trainer's own epoch time.
struct ScaleRun {
  int ranks = 1, threads = 1;
  double seconds = 0, rate = 0;  // frames/s (generation) or training states/s
  double allreduce_seconds = 0;  // training under MPI: summing the gradients
  double wait_seconds = 0;       // training under MPI: waiting for the slowest rank before each sum
};

struct ScaleBenchResult {
  int ranks = 2;
  uint64_t episodes = 0, frames = 0, train_states = 0, steps = 0;  // generated episodes and frames
  ScaleRun generate_one, generate_many, train_one, train_many;
  double generate_efficiency = 0, train_efficiency = 0;  // many / one
  double allreduce_ms_per_step = 0, allreduce_share = 0;  // of the many-rank epoch
  double wait_ms_per_step = 0, wait_share = 0;

  nlohmann::json to_json() const;
  std::string to_text() const;
};

// Throws std::runtime_error with the failing command and its last error line.
ScaleBenchResult run_scale_bench(const ScaleBenchOptions& options);

}  // namespace raygate::bench
