#pragma once
// Speed of the networks on synthetic data, with the machine's float GEMM rate measured in
// the same run so the figure can be read as a share of the roofline:
//   train: samples/s of full steps (forward, Huber loss, backward, RMSProp) at batch B;
//   infer: frames/s of batched forward passes (probabilities and GA attention).
#include <string>

#include "train/model.hpp"

namespace raygate::bench {

struct NetworkBenchOptions {
  std::string model = "ga";       // ga | concat
  int batch = 32;
  int steps = 10;                 // timed steps (after `warmup` untimed ones)
  int warmup = 2;
  int threads = 0;                // 0: all cores
  int height = 168, width = 300;
  std::string loss = "huber";     // training only
  // Training only: samples per frame (TrainOptions::frame_instructions). A step then has
  // `batch` frames and batch x frame_instructions samples; rates count frames.
  int frame_instructions = 1;
  double gemm_seconds = 1.0;      // time spent measuring the GEMM rate
};

struct NetworkBenchReport {
  std::string what;               // "train" | "infer"
  NetworkBenchOptions options;
  int threads = 0;
  double seconds = 0;             // timed wall time
  double samples_per_second = 0;  // frames/s for infer
  double gflop_per_sample = 0;    // GEMM work per sample (2 x multiply-adds)
  double gemm_gflops = 0;         // measured: float GEMM of conv2's shape, one per thread
  double roofline_samples_per_second = 0;
  double share_of_roofline = 0;
  double achieved_gflops = 0;
  double last_loss = 0;           // train: the last step's loss (finite: the run was real)
  // The same by CPU time, which other processes on the machine do not inflate: the process's
  // CPU seconds over the timed steps (spin-waits included, so it is a conservative view), and
  // the GEMM's rate per thread-CPU-second summed over threads.
  double cpu_seconds = 0;
  double samples_per_cpu_second = 0;
  double gemm_gflops_cpu = 0;     // what the threads would reach with the cores to themselves
  double share_of_roofline_cpu = 0;
};

// Multiply-adds x 2 per sample of the network's GEMM-shaped work (convs, linears; the GRU is
// per distinct instruction and negligible): forward only, or a training step (forward,
// weight gradients everywhere, input gradients for all but conv1).
double inference_flop_per_sample(const train::ModelConfig& config);
// With k instructions per frame: the convolutions once, the heads k times (per frame).
double training_flop_per_sample(const train::ModelConfig& config, int frame_instructions = 1);

// Float GEMM rate in GFLOP/s of the kernel the layers use (nn::gemm), with `threads` threads
// each running its own single-threaded product of conv2's shape ([684 x 2048] x [2048 x 64]).
double measure_gemm_gflops(int threads, double seconds, double* per_cpu_second = nullptr);

NetworkBenchReport bench_train(const NetworkBenchOptions& options);
NetworkBenchReport bench_infer(const NetworkBenchOptions& options);

std::string to_json(const NetworkBenchReport& report);
std::string to_text(const NetworkBenchReport& report);

}  // namespace raygate::bench
