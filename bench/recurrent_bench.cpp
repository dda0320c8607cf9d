#include "bench/recurrent_bench.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <omp.h>

#include "generator/catalog.hpp"
#include "generator/random.hpp"
#include "train/model.hpp"
#include "train/nn/allocator.hpp"
#include "train/nn/gemm.hpp"
#include "train/nn/threads.hpp"
#include "train/recurrent_model.hpp"
#include "train/rmsprop.hpp"

namespace raygate::bench {

namespace {
using Clock = std::chrono::steady_clock;
double cpu_now() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + t.tv_nsec * 1e-9;
}

struct Timer {
  double wall = 0, cpu = 0;
  template <class Fn>
  double run(Fn fn) {
    const auto t0 = Clock::now();
    const double c0 = cpu_now();
    const double value = fn();
    wall += std::chrono::duration<double>(Clock::now() - t0).count();
    cpu += cpu_now() - c0;
    return value;
  }
};
}  // namespace

RecurrentBenchReport bench_recurrent(const RecurrentBenchOptions& o) {
  if (o.batch < 1 || o.episodes < 1 || o.steps < 1 || o.warmup < 0 || o.threads < 0)
    throw std::runtime_error("bench: batch, episodes and steps must be positive, warmup and threads non-negative");
  if (o.batch % o.episodes != 0)
    throw std::runtime_error("bench: batch " + std::to_string(o.batch) + " is not a whole number of steps for " +
                             std::to_string(o.episodes) + " episodes");
  const int length = o.batch / o.episodes;
  RecurrentBenchReport r;
  r.options = o;
  r.threads = o.threads > 0 ? o.threads : omp_get_num_procs();
  train::nn::set_threads(r.threads);
  train::nn::keep_freed_memory();  // as `raygate` does

  const int vocabulary = static_cast<int>(Catalog::standard().vocabulary().size());
  train::ModelConfig fc;
  fc.height = o.height, fc.width = o.width, fc.vocabulary = vocabulary;
  train::RecurrentConfig rc;
  rc.height = o.height, rc.width = o.width, rc.vocabulary = vocabulary;
  if (length > rc.max_steps + 1)
    throw std::runtime_error("bench: episodes of " + std::to_string(length) + " steps exceed the time embedding's " +
                             std::to_string(rc.max_steps + 1));
  train::Model ga(fc, 7);
  train::RecurrentModel recurrent(rc, 7);
  train::RMSPropOptions ro;
  ro.lr = 1e-4;
  train::RMSProp<float> ga_opt(ga.parameters(), ro), recurrent_opt(recurrent.parameters(), ro);

  // The same frames and actions for both; one instruction per episode, repeated on its steps for GA.
  Random rng(11);
  std::vector<float> frames(static_cast<size_t>(o.batch) * 3 * o.height * o.width);
  for (float& v : frames) v = static_cast<float>(rng.below(256)) / 255.0f;
  const auto& catalog = Catalog::standard().instructions();
  std::vector<std::vector<int>> episode_instructions, sample_instructions;
  std::vector<int> actions, lengths(o.episodes, length);
  for (int e = 0; e < o.episodes; ++e) {
    episode_instructions.push_back(catalog[rng.below(catalog.size())].tokens);
    for (int t = 0; t < length; ++t) sample_instructions.push_back(episode_instructions.back());
  }
  for (int b = 0; b < o.batch; ++b) actions.push_back(static_cast<int>(rng.below(3)));

  auto ga_step = [&] {
    return train::train_step(ga, ga_opt, frames.data(), sample_instructions, actions.data(),
                             train::LossKind::cross_entropy);
  };
  auto recurrent_step = [&] {
    recurrent.zero_grad();
    recurrent.forward(frames.data(), episode_instructions, lengths);
    const double loss = recurrent.backward(actions.data(), train::LossKind::cross_entropy);
    recurrent_opt.step();
    return loss;
  };
  for (int i = 0; i < o.warmup; ++i) ga_step(), recurrent_step();
  Timer ga_time, recurrent_time;
  for (int i = 0; i < o.steps; ++i) {
    r.ga_loss = ga_time.run(ga_step);
    r.recurrent_loss = recurrent_time.run(recurrent_step);
  }
  const double samples = static_cast<double>(o.batch) * o.steps;
  r.ga_seconds = ga_time.wall / samples, r.recurrent_seconds = recurrent_time.wall / samples;
  r.ga_cpu_seconds = ga_time.cpu / samples, r.recurrent_cpu_seconds = recurrent_time.cpu / samples;
  r.ratio = r.recurrent_seconds / r.ga_seconds;
  r.cpu_ratio = r.recurrent_cpu_seconds / r.ga_cpu_seconds;
  if (!std::isfinite(r.ga_loss) || !std::isfinite(r.recurrent_loss)) throw std::runtime_error("bench: a loss is not finite");
  return r;
}

std::string to_json(const RecurrentBenchReport& r) {
  const auto& o = r.options;
  return nlohmann::json{{"bench", "train-recurrent"},
                        {"batch", o.batch},
                        {"episodes", o.episodes},
                        {"steps", o.steps},
                        {"threads", r.threads},
                        {"height", o.height},
                        {"width", o.width},
                        {"gemm_backend", train::nn::gemm_backend_name(train::nn::gemm_backend())},
                        {"ga_ms_per_sample", 1e3 * r.ga_seconds},
                        {"recurrent_ms_per_sample", 1e3 * r.recurrent_seconds},
                        {"ratio", r.ratio},
                        {"ga_cpu_ms_per_sample", 1e3 * r.ga_cpu_seconds},
                        {"recurrent_cpu_ms_per_sample", 1e3 * r.recurrent_cpu_seconds},
                        {"cpu_ratio", r.cpu_ratio},
                        {"ga_loss", r.ga_loss},
                        {"recurrent_loss", r.recurrent_loss}}
      .dump();
}

std::string to_text(const RecurrentBenchReport& r) {
  const auto& o = r.options;
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "train step per sample, %dx%d, batch %d (recurrent: %d episodes x %d steps), %d threads, %s GEMM, "
                "%d steps each, alternating\n"
                "                 wall ms   CPU ms\n"
                "  ga             %7.2f  %7.2f\n"
                "  ga-lstm        %7.2f  %7.2f\n"
                "  ratio          %7.3f  %7.3f\n",
                o.height, o.width, o.batch, o.episodes, o.batch / o.episodes, r.threads,
                train::nn::gemm_backend_name(train::nn::gemm_backend()), o.steps, 1e3 * r.ga_seconds,
                1e3 * r.ga_cpu_seconds, 1e3 * r.recurrent_seconds, 1e3 * r.recurrent_cpu_seconds, r.ratio, r.cpu_ratio);
  return buf;
}

}  // namespace raygate::bench
