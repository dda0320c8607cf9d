#include "bench/generate_bench.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "generator/rollout.hpp"
#include "generator/seeds.hpp"
#include "oracle/demonstrations.hpp"
#include "oracle/oracle.hpp"

namespace raygate::bench {
namespace {

// Counts what it is given and drops it: rollouts without a writer.
class DiscardSink final : public RolloutSink {
 public:
  void consume(EpisodeTrace&& trace) override { frames += trace.steps.size(); }
  uint64_t frames = 0;
};

// The oracle, but asking for frames, so rollouts render them and hand them to nobody.
class FrameReadingOracle final : public Policy {
 public:
  explicit FrameReadingOracle(Oracle& oracle) : oracle_(&oracle) {}
  void act(const std::vector<Observation>& batch, std::vector<Action>& actions) override { oracle_->act(batch, actions); }
  bool needs_frames() const override { return true; }
  std::string name() const override { return oracle_->name(); }

 private:
  Oracle* oracle_;
};

// A fresh folder under the system's temporary directory, removed with everything in it.
class TemporaryFolder {
 public:
  TemporaryFolder() {
    std::string pattern = (std::filesystem::temp_directory_path() / "raygate-bench-XXXXXX").string();
    if (!mkdtemp(pattern.data())) throw std::runtime_error("cannot create a temporary folder for the benchmark");
    path_ = pattern;
  }
  ~TemporaryFolder() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

double process_cpu_seconds() {
  rusage u;
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct Rate {
  double frames_per_second = 0, cpu_us_per_frame = 0;
};

}  // namespace

GenerateBenchResult run_generate_bench(const GenerateBenchOptions& o) {
  GenerateOptions g;
  g.config.width = o.width;
  g.config.height = o.height;
  g.config.validate();
  g.mode = o.mode;
  g.split = Split::Train;
  g.episodes = o.episodes;
  g.seed = 0;
  g.oracle = o.oracle;
  g.threads = resolve_threads(o.threads);

  GenerateBenchResult r;
  r.threads = g.threads;
  r.mode = to_string(o.mode);
  r.oracle = o.oracle;
  r.width = o.width;
  r.height = o.height;

  // The rollouts alone: the same episodes, rendered and labelled (and compressed), then dropped.
  auto rollouts_only = [&](bool compress) {
    Oracle oracle(g.config, parse_oracle_variant(o.oracle));
    FrameReadingOracle reader(oracle);
    RolloutPolicies policies{&reader, &reader, {}};
    RolloutOptions ro;
    ro.threads = g.threads;
    ro.batch_size = g.batch_size;
    ro.record_steps = true;
    ro.record_frames = ro.compress_frames = compress;
    const EnvConfig config = g.config;
    DiscardSink sink;
    const double cpu = process_cpu_seconds();
    const auto start = std::chrono::steady_clock::now();
    run_rollouts(config, g.episodes,
                 [&](size_t i) { return make_episode(config, g.mode, g.split, episode_seed(SeedStream::Train, 0, i)); },
                 policies, ro, &sink);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return Rate{s > 0 ? sink.frames / s : 0, 1e6 * (process_cpu_seconds() - cpu) / std::max<uint64_t>(1, sink.frames)};
  };
  const Rate render = rollouts_only(false), compress = rollouts_only(true);
  r.render_frames_per_second = render.frames_per_second;
  r.render_cpu_us_per_frame = render.cpu_us_per_frame;
  r.compress_frames_per_second = compress.frames_per_second;
  r.compress_cpu_us_per_frame = compress.cpu_us_per_frame;

  // End to end into a real shard.
  TemporaryFolder folder;
  g.out_dir = folder.path();
  const double cpu = process_cpu_seconds();
  const GenerateSummary s = generate_shard(g);
  r.cpu_us_per_frame = 1e6 * (process_cpu_seconds() - cpu) / std::max<uint64_t>(1, s.states);
  r.episodes = s.episodes;
  r.frames = s.states;
  r.seconds = s.seconds;
  r.frames_per_second = s.frames_per_second();
  r.seconds_writing = s.seconds_writing;
  r.seconds_commit = s.seconds_commit;
  r.bytes_on_disk = s.bytes_on_disk;
  r.raw_bytes = s.raw_frame_bytes;
  r.disk_share = r.raw_bytes ? static_cast<double>(r.bytes_on_disk) / r.raw_bytes : 0;
  return r;
}

nlohmann::json GenerateBenchResult::to_json() const {
  return {{"threads", threads},
          {"mode", mode},
          {"oracle", oracle},
          {"width", width},
          {"height", height},
          {"episodes", episodes},
          {"frames", frames},
          {"seconds", seconds},
          {"frames_per_second", frames_per_second},
          {"seconds_writing", seconds_writing},
          {"seconds_commit", seconds_commit},
          {"render_frames_per_second", render_frames_per_second},
          {"compress_frames_per_second", compress_frames_per_second},
          {"cpu_us_per_frame", cpu_us_per_frame},
          {"render_cpu_us_per_frame", render_cpu_us_per_frame},
          {"compress_cpu_us_per_frame", compress_cpu_us_per_frame},
          {"bytes_on_disk", bytes_on_disk},
          {"raw_bytes", raw_bytes},
          {"disk_share", disk_share}};
}

std::string GenerateBenchResult::to_text() const {
  const double rest = seconds - seconds_commit;
  char b[1024];
  std::snprintf(b, sizeof b,
                "generate: %llu episodes (%s, oracle %s), %llu frames at %dx%d, %d threads\n"
                "end to end: %.0f recorded frames/s (%.2f s; target >= 10000 on 2 cores)\n"
                "on disk: %.1f MB of %.1f MB raw frames = %.1f%% (target <= 30%%)\n"
                "where the time goes: rollouts (render, oracle, compress, and the writer's add_episode in one of "
                "the threads: %.2f s of it) %.2f s (%.0f%%), commit %.2f s (%.0f%%)\n"
                "without writing: render + oracle %.0f frames/s; + compress %.0f frames/s\n"
                "CPU time per frame (all threads): end to end %.1f us, render + oracle %.1f us, + compress %.1f us "
                "(%d cores at 100%% would give %.0f frames/s end to end)\n",
                static_cast<unsigned long long>(episodes), mode.c_str(), oracle.c_str(),
                static_cast<unsigned long long>(frames), width, height, threads, frames_per_second, seconds,
                bytes_on_disk / 1e6, raw_bytes / 1e6, 100 * disk_share, seconds_writing, rest, 100 * rest / seconds,
                seconds_commit, 100 * seconds_commit / seconds,
                render_frames_per_second, compress_frames_per_second, cpu_us_per_frame, render_cpu_us_per_frame,
                compress_cpu_us_per_frame, threads, cpu_us_per_frame > 0 ? threads * 1e6 / cpu_us_per_frame : 0.0);
  return b;
}

}  // namespace raygate::bench
