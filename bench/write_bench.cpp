#include "bench/write_bench.hpp"

#include <libdeflate.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iterator>

#include <nlohmann/json.hpp>

#include "dataset/frame_codec.hpp"
#include "dataset/shard.hpp"

namespace raygate::bench {
using namespace raygate::dataset;  // the shard writer and frame codec under test

namespace {

double thread_cpu() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + double(t.tv_nsec) * 1e-9;
}

double process_cpu() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + double(t.tv_nsec) * 1e-9;
}

double wall() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

}  // namespace

WriteBenchResult run_write_bench(const std::vector<uint8_t>& frames, int height, int width,
                                 const WriteBenchOptions& o) {
  const size_t fb = size_t(height) * size_t(width) * 3;
  if (fb == 0 || frames.size() < fb || frames.size() % fb)
    throw DatasetError("write bench: frames must be a whole number (>= 1) of " + std::to_string(width) + "x" +
                       std::to_string(height) + " RGB frames");
  const size_t n = frames.size() / fb;
  WriteBenchResult r;
  r.threads = std::max(1, o.threads);
  r.height = height;
  r.width = width;
  r.frames = n;

  // One core: every frame once through our compressor, CPU time of this thread.
  uint64_t packed = 0;
  double t = thread_cpu();
  for (size_t i = 0; i < n; ++i) packed += compress_frame(frames.data() + i * fb, height, width).bytes.size();
  double s = thread_cpu() - t;
  r.compress_us_per_frame = s / double(n) * 1e6;
  r.compress_mb_per_s_per_core = double(n * fb) / s / 1e6;
  r.compress_ratio = double(packed) / double(n * fb);

  packed = 0;
  t = thread_cpu();
  for (size_t i = 0; i < n; ++i)
    packed += compress_frame(frames.data() + i * fb, height, width, FrameCoding::Dynamic).bytes.size();
  s = thread_cpu() - t;
  r.dynamic_mb_per_s_per_core = double(n * fb) / s / 1e6;
  r.dynamic_ratio = double(packed) / double(n * fb);

  const size_t ref = std::min(n, size_t(std::max(1, o.reference_frames)));
  libdeflate_compressor* c = libdeflate_alloc_compressor(1);
  std::vector<uint8_t> out(libdeflate_zlib_compress_bound(c, fb));
  packed = 0;
  t = thread_cpu();
  for (size_t i = 0; i < ref; ++i) packed += libdeflate_zlib_compress(c, frames.data() + i * fb, fb, out.data(), out.size());
  s = thread_cpu() - t;
  libdeflate_free_compressor(c);
  r.libdeflate_mb_per_s_per_core = double(ref * fb) / s / 1e6;
  r.libdeflate_ratio = double(packed) / double(ref * fb);

  std::vector<uint8_t> copy(fb);
  t = thread_cpu();
  for (size_t i = 0; i < n; ++i) std::memcpy(copy.data(), frames.data() + i * fb, fb);
  s = thread_cpu() - t;
  r.lower_bound_mb_per_s = double(n * fb) / std::max(s, 1e-9) / 1e6;

  // A whole shard: every frame compressed on `threads` threads (one parallel loop, as the
  // generator compresses in its rendering threads), then appended, then committed.
  std::string tmpl = (std::filesystem::path(o.dir) / "raygate-write-bench-XXXXXX").string();
  if (!::mkdtemp(tmpl.data())) throw DatasetError(o.dir + ": cannot make a scratch folder for the write bench");
  const std::string dir = tmpl, path = dir + "/bench.h5";
  try {
    ShardMeta meta;
    meta.config_json = "{\"bench\":\"write\"}";
    meta.tool_version = "bench";
    meta.height = height;
    meta.width = width;
    const double cpu0 = process_cpu(), t0 = wall();
    ShardWriter writer(path, meta, r.threads);
    std::vector<CompressedFrame> chunks(n);
#pragma omp parallel for num_threads(r.threads) schedule(dynamic, 4)
    for (long k = 0; k < long(n); ++k) chunks[k] = compress_frame(frames.data() + size_t(k) * fb, height, width);
    const double ta = wall();
    r.seconds_compress = ta - t0;
    const size_t len = size_t(std::clamp(o.episode_length, 1, 65535));
    for (size_t first = 0; first < n; first += len) {
      const size_t m = std::min(len, n - first);
      EpisodeRecord e;
      e.mode = "bench";
      e.split = "train";
      e.instruction = "Go to the bench";
      e.tokens = {0, 1, 2, 3};
      e.outcome = "timeout";
      e.length = int32_t(m);
      std::vector<StepRecord> steps(m);
      for (size_t k = 0; k < m; ++k) steps[k].step = uint16_t(k);
      writer.add_episode(e, steps,
                         std::vector<CompressedFrame>(std::make_move_iterator(chunks.begin() + long(first)),
                                                      std::make_move_iterator(chunks.begin() + long(first + m))));
    }
    r.seconds_add = wall() - ta;
    const double tc = wall();
    writer.commit();
    r.seconds_commit = wall() - tc;
    r.shard_seconds = wall() - t0;
    r.cpu_us_per_frame = (process_cpu() - cpu0) / double(n) * 1e6;
    r.shard_frames_per_s = double(n) / r.shard_seconds;
    r.bytes_on_disk = std::filesystem::file_size(path);
    r.disk_ratio = double(r.bytes_on_disk) / double(n * fb);
  } catch (...) {
    std::filesystem::remove_all(dir);
    throw;
  }
  std::filesystem::remove_all(dir);
  return r;
}

nlohmann::json WriteBenchResult::to_json() const {
  return {{"threads", threads},
          {"width", width},
          {"height", height},
          {"frames", frames},
          {"compress_us_per_frame", compress_us_per_frame},
          {"compress_mb_per_s_per_core", compress_mb_per_s_per_core},
          {"compress_ratio", compress_ratio},
          {"dynamic_mb_per_s_per_core", dynamic_mb_per_s_per_core},
          {"dynamic_ratio", dynamic_ratio},
          {"libdeflate1_mb_per_s_per_core", libdeflate_mb_per_s_per_core},
          {"libdeflate1_ratio", libdeflate_ratio},
          {"memcpy_mb_per_s", lower_bound_mb_per_s},
          {"shard_seconds", shard_seconds},
          {"shard_frames_per_s", shard_frames_per_s},
          {"seconds_compress", seconds_compress},
          {"seconds_add_episode", seconds_add},
          {"seconds_commit", seconds_commit},
          {"cpu_us_per_frame", cpu_us_per_frame},
          {"bytes_on_disk", bytes_on_disk},
          {"disk_ratio", disk_ratio}};
}

std::string WriteBenchResult::to_text() const {
  char b[1024];
  std::snprintf(b, sizeof b,
                "shard write bench: %llu frames at %dx%d\n"
                "compress, one core (CPU time): %.0f MB/s = %.1f us/frame, %.1f%% of raw "
                "(dynamic codes only: %.0f MB/s, %.1f%%; libdeflate level 1: %.0f MB/s, %.1f%%; memcpy %.0f MB/s)\n"
                "whole shard, %d threads: %.0f frames/s (%.2f s: compress %.2f, add_episode %.2f, commit %.2f; "
                "%.1f us CPU/frame), %.1f%% of raw on disk\n",
                static_cast<unsigned long long>(frames), width, height, compress_mb_per_s_per_core,
                compress_us_per_frame, 100 * compress_ratio, dynamic_mb_per_s_per_core, 100 * dynamic_ratio,
                libdeflate_mb_per_s_per_core, 100 * libdeflate_ratio,
                lower_bound_mb_per_s, threads, shard_frames_per_s, shard_seconds, seconds_compress, seconds_add,
                seconds_commit, cpu_us_per_frame, 100 * disk_ratio);
  return b;
}

}  // namespace raygate::bench
