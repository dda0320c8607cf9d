#include "generator/recorder.hpp"

#include <unistd.h>

#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <algorithm>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <system_error>

#include <nlohmann/json.hpp>

#include "generator/mixture_policy.hpp"
#include "generator/seeds.hpp"

namespace raygate {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Episodes in lockstep when a learner acts: one batch at a time, the learner's batched
// inference uses the threads.
constexpr int kLearnerBatch = 64;

uint64_t fnv1a(const std::string& s) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ull;
  return h;
}

std::string clock_text(double seconds) {
  const long s = static_cast<long>(seconds + 0.5);
  char b[32];
  if (s >= 3600) std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", s / 3600, s / 60 % 60, s % 60);
  else std::snprintf(b, sizeof b, "%ld:%02ld", s / 60, s % 60);
  return b;
}

// Episodes done, frames/s and ETA on stderr: redrawn in place on a terminal (at most 5
// times a second), else one line every 5 seconds.
class ProgressLine {
 public:
  explicit ProgressLine(uint64_t total) : total_(total), tty_(isatty(STDERR_FILENO)), start_(Clock::now()), last_(start_) {}
  void update(size_t done, size_t states) {
    const double interval = tty_ ? 0.2 : 5.0;
    if (since(last_) < interval && done < total_) return;
    last_ = Clock::now();
    const double elapsed = since(start_);
    const double fps = elapsed > 0 ? states / elapsed : 0;
    const double eta = done > 0 ? elapsed * (total_ - done) / done : 0;
    std::fprintf(stderr, "%sgenerate: %zu/%" PRIu64 " episodes (%.0f%%), %zu frames, %.0f frames/s, ETA %s%s",
                 tty_ ? "\r" : "", done, total_, 100.0 * done / total_, states, fps, clock_text(eta).c_str(),
                 tty_ ? "   " : "\n");
    drawn_ = true;
  }
  ~ProgressLine() {
    if (tty_ && drawn_) std::fputc('\n', stderr);
  }

 private:
  uint64_t total_;
  bool tty_;
  bool drawn_ = false;
  Clock::time_point start_, last_;
};

}  // namespace

dataset::EpisodeRecord episode_record(const EpisodeTrace& trace, int round, double beta, const Catalog& catalog) {
  const Episode& e = trace.episode;
  const Instruction& in = catalog.instruction(e.instruction_id);
  dataset::EpisodeRecord r;
  r.seed = e.seed;
  r.mode = to_string(e.mode);
  r.split = to_string(e.split);
  r.instruction_id = e.instruction_id;
  r.instruction = in.text;
  r.tokens.assign(in.tokens.begin(), in.tokens.end());
  r.target_object = e.target().object_id;
  r.target_slot = e.target_slot;
  for (int i = 0; i < kObjectsPerEpisode; ++i)
    r.objects[i] = {e.objects[i].object_id, static_cast<float>(e.objects[i].x), static_cast<float>(e.objects[i].y)};
  r.agent_x = static_cast<float>(e.start.x);
  r.agent_y = static_cast<float>(e.start.y);
  r.agent_heading = static_cast<float>(e.start.heading);
  r.outcome = to_string(trace.final_state.outcome);
  r.length = trace.final_state.steps;
  r.round = round;
  r.beta = static_cast<float>(beta);
  return r;
}

std::vector<dataset::StepRecord> step_records(const EpisodeTrace& trace) {
  std::vector<dataset::StepRecord> rows(trace.steps.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    const StepTrace& s = trace.steps[i];
    rows[i].oracle_action = static_cast<uint8_t>(s.label);
    rows[i].action = static_cast<uint8_t>(s.action);
    rows[i].actor = static_cast<uint8_t>(s.actor);
    rows[i].step = static_cast<uint16_t>(i);
  }
  return rows;
}

ShardRecorder::ShardRecorder(dataset::ShardWriter& writer, int round, double beta)
    : writer_(&writer), round_(round), beta_(beta) {}

void ShardRecorder::consume(EpisodeTrace&& trace) {
  const size_t n = static_cast<size_t>(trace.final_state.steps);
  if (trace.steps.size() != n || (trace.frame_bytes == 0 && trace.compressed.size() != n))
    throw std::logic_error("ShardRecorder needs rollouts that record steps and frames");
  const auto rows = step_records(trace);
  const auto record = episode_record(trace, round_, beta_);
  const auto t = Clock::now();
  if (trace.frame_bytes == 0) writer_->add_episode(record, rows, std::move(trace.compressed));
  else writer_->add_episode(record, rows, trace.frames.get());
  seconds_ += since(t);
  ++episodes_;
  states_ += rows.size();
}

namespace {
// The summary of a shard already written, read from its episode table.
GenerateSummary summary_of_shard(const std::string& path, const EnvConfig& config) {
  const dataset::ShardReader reader(path);
  GenerateSummary s;
  s.shard = path;
  s.kept = true;
  s.episodes = reader.episodes().size();
  s.states = reader.num_steps();
  for (const auto& e : reader.episodes()) {
    s.successes += e.outcome == to_string(Outcome::Success);
    s.wrong_object += e.outcome == to_string(Outcome::WrongObject);
    s.timeouts += e.outcome == to_string(Outcome::Timeout);
  }
  s.bytes_on_disk = std::filesystem::file_size(path);
  s.raw_frame_bytes = s.states * static_cast<uint64_t>(config.height) * config.width * 3;
  return s;
}
}  // namespace

std::string GenerateSummary::to_string() const {
  const double n = episodes > 0 ? static_cast<double>(episodes) : 1;
  char b[512];
  std::snprintf(b, sizeof b,
                "wrote %s: %" PRIu64 " episodes, %" PRIu64 " frames (success %.1f%%, wrong object %.1f%%, "
                "timeout %.1f%%) in %.1f s, %.0f frames/s; %.1f MB on disk, %.1f%% of raw frames",
                shard.c_str(), episodes, states, 100 * successes / n, 100 * wrong_object / n, 100 * timeouts / n,
                seconds, frames_per_second(), bytes_on_disk / 1e6,
                raw_frame_bytes ? 100.0 * bytes_on_disk / raw_frame_bytes : 0.0);
  return b;
}

std::string generation_config_json(const GenerateOptions& o, const Policy& oracle, const Policy* learner, double beta,
                                   int round) {
  nlohmann::json generation = {{"mode", to_string(o.mode)},
                               {"split", to_string(o.split)},
                               {"episodes", o.episodes},
                               {"seed", o.seed},
                               {"seed_stream", to_string(SeedStream::Train)},
                               {"oracle", oracle.name()},
                               {"learner", learner ? nlohmann::json(learner->name()) : nlohmann::json(nullptr)},
                               {"beta", beta},
                               {"round", round}};
  // Only a part of a run (one rank's share) names its first episode, so a whole run's
  // config, and with it its shard's name, is what it always was.
  if (o.first_episode > 0) generation["first_episode"] = o.first_episode;
  return nlohmann::json{{"env", o.config.to_json()}, {"generation", generation}}.dump();
}

std::string shard_file_name(const GenerateOptions& o, const std::string& config_json, int round) {
  char b[160];
  std::snprintf(b, sizeof b, "shard-%s-%s-s%" PRIu64 "-r%d-%08x.h5", to_string(o.mode), to_string(o.split), o.seed,
                round, static_cast<unsigned>(fnv1a(config_json) & 0xFFFFFFFFu));
  return b;
}

GenerateSummary record_shard(const GenerateOptions& o, Policy& oracle, Policy* learner, double beta, int round) {
  namespace fs = std::filesystem;
  const auto start = Clock::now();
  o.config.validate();
  if (o.episodes < 1 || o.episodes > kMaxEpisodesPerRun)
    throw std::invalid_argument("episodes must be in [1, 2^24], got " + std::to_string(o.episodes));
  if (o.first_episode > kMaxEpisodesPerRun - o.episodes)
    throw std::invalid_argument("episodes must end by 2^24, got first episode " + std::to_string(o.first_episode));
  if (o.seed >> 32) throw std::invalid_argument("seed must be below 2^32, got " + std::to_string(o.seed));
  if (o.out_dir.empty()) throw std::invalid_argument("no output folder given");
  if (round < 0) throw std::invalid_argument("round must be >= 0, got " + std::to_string(round));
  if (o.batch_size < 1) throw std::invalid_argument("batch size must be positive");
  const int threads = resolve_threads(o.threads);
  MixturePolicy mixture(oracle, learner, beta);  // validates beta
  const bool mixed = learner && beta < 1;
  if (!mixed) learner = nullptr;  // beta 1: the oracle acts everywhere, whoever else was given

  const std::string config_json = generation_config_json(o, oracle, learner, beta, round);
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec || !fs::is_directory(o.out_dir))
    throw std::runtime_error("cannot create dataset folder " + o.out_dir + (ec ? ": " + ec.message() : ""));
  const std::string path = (fs::path(o.out_dir) / shard_file_name(o, config_json, round)).string();
  if (fs::exists(path) && o.keep_existing) return summary_of_shard(path, o.config);
  if (fs::exists(path))
    throw std::runtime_error("shard " + path + " already exists (same mode, split, seed and config); "
                             "choose another --seed or --out");

  dataset::ShardMeta meta;
  meta.config_json = config_json;
  meta.tool_version = RAYGATE_VERSION;
  meta.height = o.config.height;
  meta.width = o.config.width;
  meta.vocabulary = Catalog::standard().vocabulary();  // token id -> word; the writer checks every token
  dataset::ShardWriter writer(path, meta, threads);
  ShardRecorder recorder(writer, round, beta);

  RolloutPolicies policies;
  policies.acting = mixed ? static_cast<Policy*>(&mixture) : &oracle;
  policies.labeller = &oracle;
  if (mixed) policies.actor_of = [&](const Episode& e, int s) { return mixture.actor(e, s); };
  RolloutOptions ro;
  ro.threads = threads;
  ro.record_steps = ro.record_frames = ro.compress_frames = true;
  if (mixed && learner->needs_frames()) {
    ro.parallelism = RolloutParallelism::InsidePolicy;
    ro.batch_size = std::max(o.batch_size, kLearnerBatch);
  } else {
    ro.batch_size = o.batch_size;
  }
  const EnvConfig config = o.config;
  const EpisodeSource source = [&](size_t i) {
    return make_episode(config, o.mode, o.split, episode_seed(SeedStream::Train, o.seed, o.first_episode + i));
  };
  std::optional<ProgressLine> line;
  if (o.progress) line.emplace(o.episodes);
  const RolloutProgress progress = [&](size_t done, size_t states) {
    if (line) line->update(done, states);
  };
  const auto results = run_rollouts(config, o.episodes, source, policies, ro, &recorder, progress);
  line.reset();

  const auto commit_start = Clock::now();
  writer.commit();
  GenerateSummary s;
  s.seconds_commit = since(commit_start);
  s.shard = path;
  s.episodes = recorder.episodes();
  s.states = recorder.states();
  for (const auto& r : results) {
    s.successes += r.outcome == Outcome::Success;
    s.wrong_object += r.outcome == Outcome::WrongObject;
    s.timeouts += r.outcome == Outcome::Timeout;
  }
  s.seconds_writing = recorder.seconds_writing();
  s.bytes_on_disk = fs::file_size(path);
  s.raw_frame_bytes = s.states * static_cast<uint64_t>(o.config.height) * o.config.width * 3;
  s.seconds = since(start);
  return s;
}

}  // namespace raygate
