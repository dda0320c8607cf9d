#include "bench/render_bench.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <vector>

#include <nlohmann/json.hpp>

#include "generator/episode.hpp"
#include "generator/random.hpp"
#include "generator/render_kernels.hpp"
#include "generator/renderer.hpp"
#include "generator/seeds.hpp"

namespace raygate::bench {
namespace {

using Clock = std::chrono::steady_clock;

struct View {
  Episode episode;
  Pose pose;
};

// Varied work: every mode, the start pose (objects in view in easy and medium) and random
// poses anywhere in the room facing anywhere (walls near and far, objects in any number).
std::vector<View> make_views(const EnvConfig& config, int n, uint64_t seed) {
  std::vector<View> views;
  Random rng(seed);
  const double lo = config.agent_radius, hi = config.room_size - config.agent_radius;
  for (int i = 0; i < n; ++i) {
    View v;
    v.episode = make_episode(config, static_cast<Mode>(i % 3), Split::Train, episode_seed(SeedStream::Train, seed, i));
    v.pose = v.episode.start;
    if (i % 2) v.pose = {rng.uniform(lo, hi), rng.uniform(lo, hi), rng.uniform(-3.14159, 3.14159)};
    views.push_back(v);
  }
  return views;
}

double thread_cpu_seconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

// Keeps the compiler from dropping stores nobody reads.
inline void touch(void* p) { asm volatile("" : : "r"(p) : "memory"); }

}  // namespace

RenderBenchReport run_render_bench(const RenderBenchOptions& o) {
  if (o.frames < 0) throw std::invalid_argument("--frames must not be negative");
  if (o.frames == 0 && !(o.seconds > 0)) throw std::invalid_argument("--seconds must be positive");
  if (o.threads < 1) throw std::invalid_argument("--threads must be at least 1");
  if (o.poses < 1) throw std::invalid_argument("--poses must be at least 1");
  EnvConfig config;
  config.width = o.width;
  config.height = o.height;
  config.validate();
  const Renderer renderer(config);
  const std::vector<View> views = make_views(config, o.poses, o.seed);
  std::vector<uint8_t> frame(renderer.frame_bytes());

  RenderBenchReport r;
  r.options = o;
  r.frame_bytes = renderer.frame_bytes();
  r.kernels = renderer.kernels().name;
  r.threads = o.threads;

  // Warm up: caches, sprite cache, clocks.
  for (int i = 0; i < std::min<int>(o.poses, 256); ++i) renderer.render(views[i].episode, views[i].pose, frame.data());

  // Alternate batches of each until the budget (CPU time of this thread) is spent.
  constexpr int kBatch = 64;
  long rendered = 0, memsets = 0;
  double render_cpu = 0, memset_cpu = 0, render_wall = 0, memset_wall = 0;
  double best_render = 1e30, best_memset = 1e30;
  size_t next = 0;
  const auto done = [&] { return o.frames ? rendered >= o.frames : render_cpu >= o.seconds; };
  const auto wall_since = [](Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  while (!done()) {
    const int n = o.frames ? static_cast<int>(std::min<long>(kBatch, o.frames - rendered)) : kBatch;
    double c0 = thread_cpu_seconds();
    auto t0 = Clock::now();
    for (int i = 0; i < n; ++i) {
      const View& v = views[next];
      next = next + 1 == views.size() ? 0 : next + 1;
      renderer.render(v.episode, v.pose, frame.data());
      touch(frame.data());
    }
    const double tr = wall_since(t0), cr = thread_cpu_seconds() - c0;
    c0 = thread_cpu_seconds();
    t0 = Clock::now();
    for (int i = 0; i < n; ++i) {
      std::memset(frame.data(), static_cast<int>((memsets + i) & 0xFF), frame.size());
      touch(frame.data());
    }
    const double tm = wall_since(t0), cm = thread_cpu_seconds() - c0;
    rendered += n;
    memsets += n;
    render_cpu += cr;
    memset_cpu += cm;
    render_wall += tr;
    memset_wall += tm;
    if (n == kBatch) {
      best_render = std::min(best_render, tr);
      best_memset = std::min(best_memset, tm);
    }
  }
  r.frames = rendered;
  r.seconds = render_cpu;
  r.frames_per_second = rendered / render_cpu;
  r.memset_frames_per_second = memsets / memset_cpu;
  r.ratio_to_memset = r.frames_per_second / r.memset_frames_per_second;
  r.wall_frames_per_second = rendered / render_wall;
  r.wall_memset_frames_per_second = memsets / memset_wall;
  if (best_render < 1e30) {
    r.best_batch_frames_per_second = kBatch / best_render;
    r.best_batch_memset_frames_per_second = kBatch / best_memset;
  }

  if (o.threads > 1) {
    // Every thread renders into its own frame for the same wall time.
    const double budget = o.frames ? std::max(0.2, render_wall) : o.seconds;
    long total = 0;
    double wall = 0;
#pragma omp parallel num_threads(o.threads) reduction(+ : total)
    {
      std::vector<uint8_t> own(renderer.frame_bytes());
      size_t k = static_cast<size_t>(omp_get_thread_num()) * 97 % views.size();
#pragma omp barrier
      const auto t0 = Clock::now();
      long count = 0;
      while (std::chrono::duration<double>(Clock::now() - t0).count() < budget) {
        for (int i = 0; i < 16; ++i) {
          renderer.render(views[k].episode, views[k].pose, own.data());
          touch(own.data());
          k = k + 1 == views.size() ? 0 : k + 1;
        }
        count += 16;
      }
      const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
      total += count;
#pragma omp critical
      wall = std::max(wall, elapsed);
    }
    r.threaded_frames_per_second = total / wall;
  }
  return r;
}

std::string to_json(const RenderBenchReport& r) {
  nlohmann::json j{{"width", r.options.width},
                   {"height", r.options.height},
                   {"frame_bytes", r.frame_bytes},
                   {"kernels", r.kernels},
                   {"frames", r.frames},
                   {"cpu_seconds", r.seconds},
                   {"frames_per_second", r.frames_per_second},
                   {"memset_frames_per_second", r.memset_frames_per_second},
                   {"ratio_to_memset", r.ratio_to_memset},
                   {"gigabytes_per_second", r.frames_per_second * r.frame_bytes / 1e9},
                   {"memset_gigabytes_per_second", r.memset_frames_per_second * r.frame_bytes / 1e9},
                   {"wall_frames_per_second", r.wall_frames_per_second},
                   {"wall_memset_frames_per_second", r.wall_memset_frames_per_second},
                   {"best_batch_frames_per_second", r.best_batch_frames_per_second},
                   {"best_batch_memset_frames_per_second", r.best_batch_memset_frames_per_second},
                   {"poses", r.options.poses},
                   {"threads", r.threads}};
  if (r.threads > 1) {
    j["threaded_frames_per_second"] = r.threaded_frames_per_second;
    j["threaded_frames_per_second_per_thread"] = r.threaded_frames_per_second / r.threads;
  }
  return j.dump();
}

std::string to_text(const RenderBenchReport& r) {
  char buf[1024];
  int n = std::snprintf(buf, sizeof buf,
                        "render %dx%d (%zu bytes/frame), %s kernels, %ld frames over %d varied views, one thread:\n"
                        "  renderer  %10.0f frames/s per core  (%.2f GB/s written; wall clock %.0f, best batch %.0f)\n"
                        "  memset    %10.0f frames/s per core  (%.2f GB/s; wall clock %.0f, best batch %.0f)\n"
                        "  ratio to memset: %.3f\n",
                        r.options.width, r.options.height, r.frame_bytes, r.kernels.c_str(), r.frames, r.options.poses,
                        r.frames_per_second, r.frames_per_second * r.frame_bytes / 1e9, r.wall_frames_per_second,
                        r.best_batch_frames_per_second, r.memset_frames_per_second,
                        r.memset_frames_per_second * r.frame_bytes / 1e9, r.wall_memset_frames_per_second,
                        r.best_batch_memset_frames_per_second, r.ratio_to_memset);
  std::string s(buf, n);
  if (r.threads > 1) {
    n = std::snprintf(buf, sizeof buf, "  %d threads: %.0f frames/s together (%.0f per thread)\n", r.threads,
                      r.threaded_frames_per_second, r.threaded_frames_per_second / r.threads);
    s.append(buf, n);
  }
  return s;
}

}  // namespace raygate::bench
