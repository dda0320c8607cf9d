#pragma once
// The recorder: rollout traces become shard records, and a whole generation run (seeds ->
// episodes -> policy acts, oracle labels -> one shard) is one library call, which
// `raygate generate` and the DAgger loop share.
#include <cstdint>
#include <stdexcept>  // before dataset/shard.hpp, which uses std::runtime_error
#include <string>
#include <vector>

#include "dataset/records.hpp"
#include "dataset/shard.hpp"
#include "generator/rollout.hpp"

namespace raygate {

// The episode-table row of a finished trace (round and beta as given).
dataset::EpisodeRecord episode_record(const EpisodeTrace& trace, int round, double beta,
                                      const Catalog& catalog = Catalog::standard());
// The per-step rows of a trace (episode field 0: the writer sets it).
std::vector<dataset::StepRecord> step_records(const EpisodeTrace& trace);

// A rollout sink that appends every episode, with its frames, to a shard writer (rollouts
// deliver them in episode order).
class ShardRecorder final : public RolloutSink {
 public:
  ShardRecorder(dataset::ShardWriter& writer, int round, double beta);
  void consume(EpisodeTrace&& trace) override;

  uint64_t episodes() const { return episodes_; }
  uint64_t states() const { return states_; }
  double seconds_writing() const { return seconds_; }  // inside ShardWriter::add_episode

 private:
  dataset::ShardWriter* writer_;
  int round_;
  double beta_;
  uint64_t episodes_ = 0, states_ = 0;
  double seconds_ = 0;
};

struct GenerateOptions {
  EnvConfig config;
  Mode mode = Mode::Easy;
  Split split = Split::Train;
  uint64_t episodes = 0;  // 1 .. 2^24; episode i has seed episode_seed(Train, seed, i)
  uint64_t first_episode = 0;  // the run's episodes are first_episode .. first_episode + episodes - 1
  uint64_t seed = 0;      // run seed, < 2^32
  std::string out_dir;    // dataset folder; created when missing
  std::string oracle = "direct";  // oracle variant (oracle/oracle.hpp), used by generate_shard
  int threads = 0;       // 0: all cores
  int batch_size = 16;   // episodes in lockstep per thread; small keeps frames in flight few
  bool progress = false; // progress line on stderr (redrawn on a TTY, else every few seconds)
  // A shard of the same name already there is kept instead of refused: the same name is the
  // same config, so it holds what this run would write (a rerun of a job stopped part-way).
  bool keep_existing = false;
};

struct GenerateSummary {
  std::string shard;  // path of the committed shard
  bool kept = false;  // an existing shard was kept (GenerateOptions::keep_existing); times are 0
  uint64_t episodes = 0, states = 0;
  uint64_t successes = 0, wrong_object = 0, timeouts = 0;
  double seconds = 0;          // wall time, end to end
  double seconds_writing = 0;  // in ShardWriter::add_episode (in a rollout thread, overlapping the others' rendering)
  double seconds_commit = 0;   // of which in ShardWriter::commit (checksums, verify, rename)
  uint64_t bytes_on_disk = 0;
  uint64_t raw_frame_bytes = 0;  // states * height * width * 3
  double frames_per_second() const { return seconds > 0 ? states / seconds : 0; }
  std::string to_string() const;  // one summary line
};

// The file name of the shard a run writes: shard-<mode>-<split>-s<seed>-r<round>-<hash>.h5,
// hash over the full config JSON, so different runs get different names and the same run
// the same name.
std::string shard_file_name(const GenerateOptions& options, const std::string& config_json, int round);
// The config JSON stored in the shard: {"env": EnvConfig, "generation": {...}}.
std::string generation_config_json(const GenerateOptions& options, const Policy& oracle, const Policy* learner,
                                   double beta, int round);

// Runs options.episodes episodes and writes them as one new shard into options.out_dir:
// `oracle` labels every state and acts, or, with a learner and beta < 1, the DAgger mixture
// acts (the oracle with probability beta per step). Refuses to overwrite an existing shard.
// Holds at most a few batches of frames in memory.
GenerateSummary record_shard(const GenerateOptions& options, Policy& oracle, Policy* learner = nullptr,
                             double beta = 1, int round = 0);

}  // namespace raygate
