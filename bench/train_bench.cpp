#include "bench/train_bench.hpp"

#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <vector>

#include <nlohmann/json.hpp>
#include <omp.h>

#include "generator/catalog.hpp"
#include "generator/random.hpp"
#include "train/nn/gemm.hpp"
#include "train/nn/threads.hpp"

namespace raygate::bench {

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
double cpu_now(clockid_t clock) {
  timespec t;
  clock_gettime(clock, &t);
  return t.tv_sec + t.tv_nsec * 1e-9;
}

train::ModelConfig config_of(const NetworkBenchOptions& o) {
  train::ModelConfig c;
  c.kind = train::parse_model_kind(o.model);
  c.height = o.height;
  c.width = o.width;
  c.vocabulary = static_cast<int>(Catalog::standard().vocabulary().size());
  return c;
}

struct MacCount {
  double forward = 0, weight_grad = 0, input_grad = 0;
};

// The network's multiply-adds, the heads (linears) counted `heads` times: once per sample
// of a frame.
MacCount macs(const train::ModelConfig& config, int heads = 1) {
  const train::Model shape_only(config);  // cheap at this size; gives the exact shapes
  MacCount m;
  for (int i = 0; i < 3; ++i) {
    const auto& s = shape_only.conv_shape(i);
    const double n = static_cast<double>(s.positions()) * s.patch() * s.out_channels;
    m.forward += n;
    m.weight_grad += n;
    if (i > 0) m.input_grad += n;
  }
  double linear = static_cast<double>(shape_only.feature_size() + (config.kind == train::ModelKind::concat ? config.hidden : 0)) * config.fc +
                  static_cast<double>(config.fc) * config.actions;
  if (config.kind == train::ModelKind::gated_attention) linear += static_cast<double>(config.hidden) * 64;
  linear *= heads;
  m.forward += linear;
  m.weight_grad += linear;
  m.input_grad += linear;
  return m;
}

struct SyntheticBatch {
  std::vector<float> frames;
  std::vector<std::vector<int>> instructions;
  std::vector<int> actions;
};

SyntheticBatch synthetic_batch(const train::ModelConfig& c, int batch, uint64_t seed) {
  Random rng(seed);
  SyntheticBatch s;
  s.frames.resize(static_cast<size_t>(batch) * 3 * c.height * c.width);
  for (float& v : s.frames) v = static_cast<float>(rng.below(256)) / 255.0f;
  const auto& instructions = Catalog::standard().instructions();
  for (int b = 0; b < batch; ++b) {
    s.instructions.push_back(instructions[rng.below(instructions.size())].tokens);
    s.actions.push_back(static_cast<int>(rng.below(c.actions)));
  }
  return s;
}

void validate(const NetworkBenchOptions& o) {
  if (o.batch < 1 || o.steps < 1 || o.warmup < 0 || o.threads < 0 || o.frame_instructions < 1)
    throw std::runtime_error(
        "bench: batch, steps and frame instructions must be positive, warmup and threads non-negative");
}

int apply_threads(int threads) {
  const int n = threads > 0 ? threads : omp_get_num_procs();
  train::nn::set_threads(n);
  return n;
}

void finish(NetworkBenchReport& r, double gflop_per_sample) {
  r.samples_per_second = r.options.batch * r.options.steps / r.seconds;
  r.samples_per_cpu_second = r.options.batch * r.options.steps / r.cpu_seconds;
  r.gflop_per_sample = gflop_per_sample;
  r.gemm_gflops = measure_gemm_gflops(r.threads, r.options.gemm_seconds, &r.gemm_gflops_cpu);
  // Per CPU-second, the network's GEMM work against one thread's GEMM rate per CPU-second.
  r.share_of_roofline_cpu = r.samples_per_cpu_second * gflop_per_sample / (r.gemm_gflops_cpu / r.threads);
  r.roofline_samples_per_second = r.gemm_gflops / gflop_per_sample;
  r.share_of_roofline = r.samples_per_second / r.roofline_samples_per_second;
  r.achieved_gflops = r.samples_per_second * gflop_per_sample;
}
}  // namespace

double inference_flop_per_sample(const train::ModelConfig& config) { return 2.0 * macs(config).forward; }

double training_flop_per_sample(const train::ModelConfig& config, int frame_instructions) {
  const MacCount m = macs(config, frame_instructions);
  return 2.0 * (m.forward + m.weight_grad + m.input_grad);
}

double measure_gemm_gflops(int threads, double seconds, double* per_cpu_second) {
  const int m = 684, k = 2048, n = 64;  // conv2 at 3x168x300: positions x patch x channels
  double rate = 0, cpu_rate = 0;
  // Each thread's own rate (its work over its own time), summed: the rate of all cores at once.
#pragma omp parallel num_threads(threads) reduction(+ : rate, cpu_rate)
  {
    std::vector<float> a(static_cast<size_t>(m) * k), b(static_cast<size_t>(k) * n), c(static_cast<size_t>(m) * n);
    std::mt19937 random(1234 + omp_get_thread_num());
    std::uniform_real_distribution<float> uniform(-1, 1);
    for (float& x : a) x = uniform(random);
    for (float& x : b) x = uniform(random);
    const auto product = [&] { train::nn::gemm(false, false, m, n, k, a.data(), k, b.data(), n, c.data(), n, false); };
    product();  // warm up
#pragma omp barrier
    const auto start = Clock::now();
    const double cpu0 = cpu_now(CLOCK_THREAD_CPUTIME_ID);
    long reps = 0;
    do {
      product();
      ++reps;
    } while (since(start) < seconds);
    const double elapsed = since(start);
    rate += 2.0 * m * n * k * reps / elapsed / 1e9 + 0.0f * c[0];
    cpu_rate += 2.0 * m * n * k * reps / (cpu_now(CLOCK_THREAD_CPUTIME_ID) - cpu0) / 1e9;
  }
  if (per_cpu_second) *per_cpu_second = cpu_rate;
  return rate;
}

NetworkBenchReport bench_train(const NetworkBenchOptions& o) {
  validate(o);
  NetworkBenchReport r;
  r.what = "train";
  r.options = o;
  r.threads = apply_threads(o.threads);
  const train::ModelConfig c = config_of(o);
  train::Model model(c, 7);
  train::RMSPropOptions ro;
  ro.lr = 1e-4;
  train::RMSProp<float> optimiser(model.parameters(), ro);
  const int k = o.frame_instructions;
  // k samples per frame: frame f serves samples f*k .. f*k + k-1 (the frames past `batch` go unused).
  const SyntheticBatch data = synthetic_batch(c, o.batch * k, 11);
  std::vector<int> frame_of;
  if (k > 1)
    for (int i = 0; i < o.batch * k; ++i) frame_of.push_back(i / k);
  const train::LossKind loss = train::parse_loss_kind(o.loss);
  auto step = [&] {
    return train::train_step(model, optimiser, data.frames.data(), data.instructions, data.actions.data(), loss,
                             train::FrameLayout::chw, frame_of);
  };
  for (int i = 0; i < o.warmup; ++i) step();
  const auto t0 = Clock::now();
  const double cpu0 = cpu_now(CLOCK_PROCESS_CPUTIME_ID);
  for (int i = 0; i < o.steps; ++i) r.last_loss = step();
  r.seconds = since(t0);
  r.cpu_seconds = cpu_now(CLOCK_PROCESS_CPUTIME_ID) - cpu0;
  finish(r, training_flop_per_sample(c, k) / 1e9);
  return r;
}

NetworkBenchReport bench_infer(const NetworkBenchOptions& o) {
  validate(o);
  NetworkBenchReport r;
  r.what = "infer";
  r.options = o;
  r.threads = apply_threads(o.threads);
  const train::ModelConfig c = config_of(o);
  train::Model model(c, 7);
  const SyntheticBatch data = synthetic_batch(c, o.batch, 11);
  for (int i = 0; i < o.warmup; ++i) model.forward(data.frames.data(), data.instructions);
  const auto t0 = Clock::now();
  const double cpu0 = cpu_now(CLOCK_PROCESS_CPUTIME_ID);
  for (int i = 0; i < o.steps; ++i) model.forward(data.frames.data(), data.instructions);
  r.seconds = since(t0);
  r.cpu_seconds = cpu_now(CLOCK_PROCESS_CPUTIME_ID) - cpu0;
  finish(r, inference_flop_per_sample(c) / 1e9);
  return r;
}

std::string to_json(const NetworkBenchReport& r) {
  nlohmann::json j = {{"bench", r.what},
                      {"model", r.options.model},
                      {"batch", r.options.batch},
                      {"frame_instructions", r.options.frame_instructions},
                      {"steps", r.options.steps},
                      {"threads", r.threads},
                      {"height", r.options.height},
                      {"width", r.options.width},
                      {"seconds", r.seconds},
                      {"samples_per_second", r.samples_per_second},
                      {"gflop_per_sample", r.gflop_per_sample},
                      {"achieved_gflops", r.achieved_gflops},
                      {"gemm_backend", train::nn::gemm_backend_name(train::nn::gemm_backend())},
                      {"gemm_gflops", r.gemm_gflops},
                      {"roofline_samples_per_second", r.roofline_samples_per_second},
                      {"share_of_roofline", r.share_of_roofline},
                      {"cpu_seconds", r.cpu_seconds},
                      {"samples_per_cpu_second", r.samples_per_cpu_second},
                      {"gemm_gflops_cpu", r.gemm_gflops_cpu},
                      {"share_of_roofline_cpu", r.share_of_roofline_cpu}};
  if (r.what == "train") {
    j["loss"] = r.options.loss;
    j["last_loss"] = r.last_loss;
  }
  return j.dump();
}

std::string to_text(const NetworkBenchReport& r) {
  char buf[1024];
  const char* unit = r.what == "train" ? "samples/s" : "frames/s";
  std::snprintf(buf, sizeof buf,
                "%s %s: batch %d%s, %dx%d, %d threads, %d steps in %.2f s\n"
                "  %.1f %s (%.1f GFLOP/s of GEMM work, %.3f GFLOP per sample)\n"
                "  float GEMM (%s) measured now: %.1f GFLOP/s -> roofline %.1f %s; reached %.0f%%\n"
                "  by CPU time: %.1f %s per CPU-second (GEMM %.1f GFLOP/s per thread-CPU-second x %d); reached %.0f%%\n",
                r.what.c_str(), r.options.model.c_str(), r.options.batch,
                r.options.frame_instructions > 1
                    ? (" frames x " + std::to_string(r.options.frame_instructions) + " instructions").c_str()
                    : "",
                r.options.height, r.options.width, r.threads,
                r.options.steps, r.seconds, r.samples_per_second, unit, r.achieved_gflops, r.gflop_per_sample,
                train::nn::gemm_backend_name(train::nn::gemm_backend()), r.gemm_gflops, r.roofline_samples_per_second,
                unit, 100 * r.share_of_roofline, r.samples_per_cpu_second, unit, r.gemm_gflops_cpu / r.threads,
                r.threads, 100 * r.share_of_roofline_cpu);
  return buf;
}

}  // namespace raygate::bench
