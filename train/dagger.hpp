#pragma once
// Imitation learning as the paper runs it: outer rounds of data generation and training.
// Round r of R (1-based):
//   1. beta_r: BC always 1; DAgger 1 - (r-1)/(R-1), so 1 in round 1 falling linearly to 0
//      in round R (R = 1: beta 1).
//   2. K episodes on train maps (seed stream Train, run seed round_run_seed(seed, r), so
//      every round has maps of its own) into a new shard RUN_DIR/data/...-r<r>-....h5: the
//      oracle acts with probability beta per step, the previous round's network otherwise;
//      every state is labelled with the oracle's action; the shard records round and beta.
//   3. E epochs over the shards of rounds 1..r, warm-started from round r-1's weights and
//      optimiser state -> RUN_DIR/round-<r>.h5.
//   4. The evaluator (MT accuracy, given by the caller) -> RUN_DIR/curve.json.
//   5. RUN_DIR/state.json, written atomically: the round is finished.
// After round R, RUN_DIR/final.h5 is round R's checkpoint. A killed run resumes from its last
// finished round (a round's committed shard is reused; its training resumes from the last
// epoch's checkpoint), and ends with the same weights as an uninterrupted run at the same
// thread count.
// Under mpirun the ranks split each round's episodes (each writes its share into a shard of
// its own, running the learner on its own episodes) and train data-parallel; rank 0 writes
// the checkpoints and evaluates, and the other ranks wait for it at the next round.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "generator/config.hpp"
#include "generator/episode.hpp"
#include "train/learned_policy.hpp"
#include "train/model.hpp"
#include "train/train_config.hpp"

namespace raygate::train {

enum class ImitationAlgo { bc, dagger };
ImitationAlgo parse_imitation_algo(const std::string& s);  // "bc" | "dagger"; throws otherwise
std::string algo_name(ImitationAlgo a);

// The oracle's share of the steps in round `round` (1-based) of `rounds` (see above).
double round_beta(ImitationAlgo algo, int round, int rounds);
// The run seed of the train maps of a round: seed + round * 0x9E3779B9 mod 2^32, distinct
// for every round of a run.
uint64_t round_run_seed(uint64_t seed, int round);

struct DaggerOptions {
  ImitationAlgo algo = ImitationAlgo::dagger;
  ModelKind model = ModelKind::gated_attention;
  Mode mode = Mode::Easy;
  int rounds = 4;
  int episodes_per_round = 300;
  uint64_t seed = 1;               // maps, initial weights, shuffles; < 2^32
  std::string oracle = "direct";   // oracle variant: labels (and acts with probability beta)
  EnvConfig env;                   // image size etc.
  TrainConfig train;               // each round's training (epochs: per round, over all shards so far)
  int threads = 0;                 // 0: every core (results are reproducible per thread count)
  std::string out_dir;             // RUN_DIR
  bool progress = true;            // progress lines on stderr
  // A BC run dir with otherwise the same options. DAgger's round 1 (beta 1) is BC's round 1
  // bit for bit, so when that run has finished its round 1, this run copies the round's shard
  // and checkpoint instead of generating and training them again. Not part of to_json():
  // the result is the same either way.
  std::string first_round_from;
  // ga-lstm: a ga checkpoint whose encoder round 1's network starts from (TrainOptions::encoder_from).
  std::string encoder_from;
  // A checkpoint of the same model whose weights round 1 starts from, as each later round
  // starts from the round before (e.g. an easy run's final.h5 for a medium run).
  std::string warm_start;

  void validate() const;  // throws std::invalid_argument (SettingError for a setting) naming the bad option
  // Everything that determines the result (not threads or progress), with its schema
  // version: a resumed run must match the state file's.
  nlohmann::json to_json() const;
};

// A recorded to_json() of any schema as the current schema's (version 1 through
// migrate_v1_settings). Throws std::invalid_argument for a record of a newer schema or one
// made with a setting since removed.
nlohmann::json migrate_options_record(const nlohmann::json& recorded);

struct RoundRecord {
  int round = 0;
  double beta = 1;
  uint64_t run_seed = 0;
  // The round's shard, or under mpirun the ranks' shards (one each, rank order); paths.
  std::vector<std::string> shards;
  std::string checkpoint;
  uint64_t episodes = 0, states = 0;
  uint64_t oracle_steps = 0, learner_steps = 0;  // who acted, counted from the shard
  uint64_t successes = 0;          // episodes of the acting (mixture) policy that succeeded
  double train_loss = 0, val_accuracy = 0, samples_per_second = 0;
  nlohmann::json eval;             // the evaluator's report (null when none)
  double seconds = 0;              // wall time of the round (summed over resumes)
};
nlohmann::json to_json(const RoundRecord& r);
RoundRecord round_from_json(const nlohmann::json& j);

struct DaggerResult {
  std::vector<RoundRecord> rounds;  // every finished round, resumed ones included
  std::string final_checkpoint;     // RUN_DIR/final.h5
  int resumed_from = 0;             // rounds found finished when this call started
};

// Evaluates a round's checkpoint; returns a JSON object with at least "accuracy" (e.g. the
// MT AccuracyReport of eval/accuracy.hpp). Called after each round.
using RoundEvaluator = std::function<nlohmann::json(const std::string& checkpoint, int round)>;

// Runs (or resumes) the loop. Throws std::invalid_argument for bad options,
// std::runtime_error naming RUN_DIR when its state file was written with other options.
DaggerResult run_dagger(const DaggerOptions& options, const RoundEvaluator& evaluate = nullptr);

// The state file of a run dir, or an empty result when there is none. Throws
// std::runtime_error naming the file when it is unreadable.
DaggerResult read_dagger_state(const std::string& run_dir);

}  // namespace raygate::train
