#include "bench/generate_bench.hpp"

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
    const auto start = std::chrono::steady_clock::now();
    run_rollouts(config, g.episodes,
                 [&](size_t i) { return make_episode(config, g.mode, g.split, episode_seed(SeedStream::Train, 0, i)); },
                 policies, ro, &sink);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return s > 0 ? sink.frames / s : 0;
  };
  r.render_frames_per_second = rollouts_only(false);
  r.compress_frames_per_second = rollouts_only(true);

  // End to end into a real shard.
  TemporaryFolder folder;
  g.out_dir = folder.path();
  const GenerateSummary s = generate_shard(g);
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
          {"bytes_on_disk", bytes_on_disk},
          {"raw_bytes", raw_bytes},
          {"disk_share", disk_share}};
}

std::string GenerateBenchResult::to_text() const {
  const double rest = seconds - seconds_writing - seconds_commit;
  char b[1024];
  std::snprintf(b, sizeof b,
                "generate: %llu episodes (%s, oracle %s), %llu frames at %dx%d, %d threads\n"
                "end to end: %.0f recorded frames/s (%.2f s; target >= 10000 on 2 cores)\n"
                "on disk: %.1f MB of %.1f MB raw frames = %.1f%% (target <= 30%%)\n"
                "where the time goes: rollouts (render, oracle, compress) %.2f s (%.0f%%), shard writer "
                "add_episode %.2f s (%.0f%%), commit %.2f s (%.0f%%)\n"
                "without writing: render + oracle %.0f frames/s; + compress %.0f frames/s\n",
                static_cast<unsigned long long>(episodes), mode.c_str(), oracle.c_str(),
                static_cast<unsigned long long>(frames), width, height, threads, frames_per_second, seconds,
                bytes_on_disk / 1e6, raw_bytes / 1e6, 100 * disk_share, rest, 100 * rest / seconds,
                seconds_writing, 100 * seconds_writing / seconds, seconds_commit, 100 * seconds_commit / seconds,
                render_frames_per_second, compress_frames_per_second);
  return b;
}

}  // namespace raygate::bench
