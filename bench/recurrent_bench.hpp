#pragma once
// What the recurrent network (train/recurrent_model.hpp) costs per training sample beside
// the feed-forward Gated-Attention network, on synthetic data at the same batch: `batch`
// frames per step for GA, `episodes` episodes of batch / episodes steps for the recurrent
// one (one sample = one step). The two alternate step by step, so a machine that other work
// slows down slows both alike; wall and process CPU time are both kept.
// `raygate bench recurrent` runs it.
#include <string>

namespace raygate::bench {

struct RecurrentBenchOptions {
  int batch = 32;     // samples (frames) per step, both networks
  int episodes = 4;   // the recurrent batch: episodes x (batch / episodes) steps
  int steps = 6;      // timed steps of each network (after `warmup` untimed ones)
  int warmup = 1;
  int threads = 0;    // 0: all cores
  int height = 168, width = 300;
};

struct RecurrentBenchReport {
  RecurrentBenchOptions options;
  int threads = 0;
  // Per sample of a whole training step (zero_grad, forward, cross-entropy, backward, RMSProp).
  double ga_seconds = 0, recurrent_seconds = 0;          // wall
  double ga_cpu_seconds = 0, recurrent_cpu_seconds = 0;  // process CPU
  double ratio = 0, cpu_ratio = 0;                        // recurrent / GA
  double ga_loss = 0, recurrent_loss = 0;                 // the last step's (finite: the run was real)
};

RecurrentBenchReport bench_recurrent(const RecurrentBenchOptions& options);
std::string to_json(const RecurrentBenchReport& report);
std::string to_text(const RecurrentBenchReport& report);

}  // namespace raygate::bench
