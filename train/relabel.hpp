#pragma once
// Relabelling: a recorded state shows a whole scene, and the oracle knows the best action
// from it towards any object of that scene. So one state can teach every training
// instruction that picks out exactly one object of its scene, not only the instruction its
// episode was recorded for. Each epoch, each training sample is shown with one of its
// state's (instruction, oracle action) choices, drawn at random: several times the
// grounding examples from the same episodes. A share of the samples keeps the recorded
// instruction, since the states on the way to the recorded object are the ones a learner
// that follows its instruction meets. Test instructions are never used (zero-shot
// stays zero-shot). docs/training.md: what it does to accuracy.
#include <cstdint>
#include <string>
#include <vector>

#include "dataset/records.hpp"
#include "generator/config.hpp"
#include "generator/episode.hpp"
#include "train/batches.hpp"

namespace raygate::train {

// One way to show a state: the instruction and the oracle's action for its object.
struct RelabelChoice {
  int instruction_id = 0;
  uint8_t label = 0;  // 0 turn left, 1 turn right, 2 forward
  uint8_t slot = 0;   // the scene's object the instruction picks out
};

// The episode of a shard's row to replay: the generator's own episode for the row's seed
// when it is the recorded scene, else the row as recorded. Rows keep positions as float32,
// and near one of its thresholds the oracle's choice can flip on that rounding (an oracle
// keeping 24 units from wrong objects, in a throwaway build, flipped at the first step of one
// medium episode in 400), so a replay of the rounded scene need not reproduce the labels.
Episode replay_episode(const EnvConfig& config, const dataset::EpisodeRecord& record);

class Relabels {
 public:
  // Replays every episode of `data` from its start pose with its recorded actions, in the
  // world of each shard's own config, and asks the direct oracle for every other object
  // that a training instruction picks out. Throws DatasetError when a replay does not
  // match the recording (another world) or a shard was not labelled by the direct oracle.
  Relabels(const TrainingData& data, int threads);

  // The choices of a state; the first is the recorded instruction and label.
  const std::vector<RelabelChoice>& choices(StateRef s) const { return choices_[s.shard][s.row]; }
  // Mean number of choices per state (for the progress line).
  double mean_choices() const;

 private:
  std::vector<std::vector<std::vector<RelabelChoice>>> choices_;  // [shard][row]
};

// Which choice each of an epoch's samples shows: with probability `share` one of the other
// choices of its state, drawn uniformly, else the recorded one (0). Seeded by (seed, epoch)
// like the shuffle, so resume needs no state beyond them.
std::vector<uint32_t> relabel_plan(const Relabels& relabels, const std::vector<StateRef>& states, double share,
                                   uint64_t seed, int epoch);

// The same for whole-episode batches (BatchPlan::episode_lengths: consecutive runs of
// `states`): one draw per episode, its choice shown at every step, so an episode keeps one
// instruction and the oracle's labels towards that instruction's object. An episode's
// states share their scene, so their choices name the same targets in the same order.
std::vector<uint32_t> episode_relabel_plan(const Relabels& relabels, const std::vector<StateRef>& states,
                                           const std::vector<uint32_t>& episode_lengths, double share, uint64_t seed,
                                           int epoch);

// "No choice" in extra_choices' table (a state with fewer choices than asked for).
inline constexpr uint32_t kNoChoice = 0xffffffffu;

// Up to `extra` more choices per state, shown with the same frame (the frame's
// convolutions then serve all of them; TrainConfig::frame_instructions), drawn uniformly
// without replacement among the state's choices other than plan[i], kNoChoice where it has
// fewer. [states.size() * extra], state by state; seeded by (seed, epoch) like the plan.
std::vector<uint32_t> extra_choices(const Relabels& relabels, const std::vector<StateRef>& states,
                                    const std::vector<uint32_t>& plan, int extra, uint64_t seed, int epoch);

}  // namespace raygate::train
