#pragma once
// Accuracy of a policy: greedy rollouts on maps from the evaluation seed streams (never a
// training seed), the share reaching the correct object within T with a 95% Wilson
// interval, the mean episode length, and how the failures ended.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "generator/catalog.hpp"
#include "generator/rollout.hpp"
#include "generator/seeds.hpp"

namespace raygate {

struct Interval {
  double low = 0, high = 0;
};
// Wilson score interval for `successes` of `trials` at normal quantile z (1.96: 95%).
Interval wilson_interval(uint64_t successes, uint64_t trials, double z = 1.959963984540054);

// Multitask evaluation (split train: train instructions on unseen maps) draws from MtEval,
// zero-shot (split test) from ZslEval.
SeedStream eval_stream(Split split);

struct EvalOptions {
  EnvConfig config;
  Mode mode = Mode::Easy;
  Split split = Split::Train;
  uint64_t episodes = 500;  // 1 .. 2^24
  uint64_t seed = 0;        // run seed, < 2^32
  int threads = 0;          // 0: all cores
  int batch_size = 64;      // episodes in lockstep
  // Batches for thread-safe policies that read true state (the oracle); InsidePolicy for
  // a network that parallelises its own batched inference.
  RolloutParallelism parallelism = RolloutParallelism::Batches;
};

// The evaluation episodes: index i -> make_episode(mode, split, episode_seed(eval_stream(split), seed, i)).
EpisodeSource eval_episodes(const EvalOptions& options);

// Episodes and successes among those whose correct object is of one type: where the failures
// concentrate (e.g. keycards and skullkeys, a few pixels wide at the start of an episode).
struct TypeScore {
  std::string type;  // torch, pillar, keycard, skullkey, armor
  uint64_t episodes = 0, successes = 0;
};

// Episodes and successes per instruction: superlatives ("largest object") and small
// targets are where a network's grounding fails (docs/notes/2026-12-12-loops.md).
struct InstructionScore {
  int instruction_id = 0;
  std::string text;  // "Go to the largest object"
  uint64_t episodes = 0, successes = 0;
};

struct AccuracyReport {
  std::string policy, mode, split;
  uint64_t episodes = 0, successes = 0, wrong_object = 0, timeouts = 0;
  double accuracy = 0, ci_low = 0, ci_high = 0;
  double mean_length = 0;  // actions per episode, over all episodes
  double wrong_object_rate = 0, timeout_rate = 0;
  // Timeouts that came back to a pose: a greedy network then loops until T (eval/loops.hpp).
  // Filled by evaluate_accuracy.
  uint64_t looped_timeouts = 0;
  double looped_timeout_rate = 0;
  std::vector<TypeScore> by_target_type;  // filled by evaluate_accuracy, in catalog type order
  // Filled by evaluate_accuracy: the instructions evaluated, in instruction id order.
  std::vector<InstructionScore> by_instruction;
  std::vector<EpisodeResult> results;  // per episode, in episode order (summarize keeps them)

  // {"accuracy", "ci_low", "ci_high", "episodes", "mean_length", "wrong_object_rate",
  //  "timeout_rate", "looped_timeout_rate", "mode", "split", "policy",
  //  "by_target_type": {type: {episodes, successes, accuracy}},
  //  "by_instruction": {text: {episodes, successes, accuracy}}, ...}
  nlohmann::json to_json() const;
  // {"outcomes": [outcome per episode], "lengths": [actions per episode]}, in episode order:
  // what `raygate eval --json` adds, so that another evaluation of the same maps (Python's
  // raygate.evaluate) can be compared episode by episode.
  nlohmann::json per_episode_json() const;
  std::string to_text() const;  // a few readable lines, with the five hardest instructions
};

AccuracyReport summarize(const std::vector<EpisodeResult>& results, const std::string& policy, Mode mode,
                         Split split);

// Per target type, over the episodes `source` made (results[i] is episode source(i)).
std::vector<TypeScore> score_by_target_type(const std::vector<EpisodeResult>& results, const EpisodeSource& source,
                                            const Catalog& catalog = Catalog::standard());

// Per instruction, over the episodes `source` made; only instructions with episodes.
std::vector<InstructionScore> score_by_instruction(const std::vector<EpisodeResult>& results,
                                                   const EpisodeSource& source,
                                                   const Catalog& catalog = Catalog::standard());

// Runs the policy greedily on options.episodes evaluation episodes. `sink`, when given,
// receives every episode (with steps; with frames when `record_frames`), e.g. for videos.
AccuracyReport evaluate_accuracy(const EvalOptions& options, Policy& policy, RolloutSink* sink = nullptr,
                                 bool record_frames = false);

}  // namespace raygate
