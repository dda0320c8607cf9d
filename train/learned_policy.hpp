#pragma once
// The learned policy: a trained network acting in rollouts. act() sees many episodes in
// lockstep and runs batched forwards (the recurrent network one step of each episode, with
// the episode's memory from its earlier steps) (frames -> [B,H,W,3] floats / 255, the instruction's
// token ids from the catalog), then takes the argmax action (greedy, the default) or draws
// one from the network's probabilities (sample). The draw is a coin of (episode seed, step),
// so it is deterministic too: the same observations give the same actions (for a fixed
// thread count).
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "generator/policy.hpp"
#include "train/model.hpp"
#include "train/recurrent_model.hpp"

namespace raygate::train {

// How an action is chosen from the network's probabilities. A greedy memoryless policy that
// errs at one of two views sways between them until T; a sampled one leaves such a loop
// after a few steps (docs/notes/2026-12-13-sampled-actions-and-scan-oracle.md).
enum class ActionChoice { greedy, sample };
ActionChoice parse_action_choice(const std::string& name);  // "greedy" | "sample"; throws otherwise
std::string action_choice_name(ActionChoice c);

class LearnedPolicy : public Policy {
 public:
  // `threads` >= 1 (0: every core); batches larger than `max_batch` are split, to bound
  // activation memory (a 3x168x300 frame needs about 2 MB of activations).
  explicit LearnedPolicy(std::unique_ptr<Model> model, int threads = 0, int max_batch = 64,
                         ActionChoice choice = ActionChoice::greedy);
  // The recurrent network: every act() call must hold every running episode (rollouts step
  // them in lockstep), each step in order from its first.
  explicit LearnedPolicy(std::unique_ptr<RecurrentModel> model, int threads = 0, int max_batch = 64,
                         ActionChoice choice = ActionChoice::greedy);

  void act(const std::vector<Observation>& batch, std::vector<Action>& actions) override;
  bool needs_frames() const override { return true; }
  bool has_memory() const override { return recurrent_ != nullptr; }
  std::string name() const override;  // "learned-ga", or "learned-ga-sampled"

  // The frame size the network was built for: rollouts must render at this size.
  int height() const;
  int width() const;

 private:
  // Fills frames_ and tokens_ with observations [begin, begin + n).
  void prepare(const std::vector<Observation>& batch, size_t begin, size_t n);
  void act_recurrent(const std::vector<Observation>& batch, std::vector<Action>& actions);

  std::unique_ptr<Model> model_;
  std::unique_ptr<RecurrentModel> recurrent_;
  // The recurrent network's memory of each running episode, by the episode's address (a
  // rollout keeps an episode in place while it runs); only the last call's episodes are kept.
  std::map<const Episode*, RecurrentState<float>> memory_;
  int threads_;
  int max_batch_;
  ActionChoice choice_;
  std::vector<float> frames_;                 // [B, H, W, 3]
  std::vector<std::vector<int>> tokens_;      // [B][words]
};

// The policy of a checkpoint (any model kind, at its own image size). Throws
// CheckpointError naming the file when it cannot be read.
std::unique_ptr<LearnedPolicy> load_learned_policy(const std::string& checkpoint, int threads = 0,
                                                   ActionChoice choice = ActionChoice::greedy);

// Index of the largest of n values (the first on ties).
int argmax(const float* values, int n);
// The index whose cumulative probability first exceeds `coin` in [0, 1) (the last index if
// rounding leaves the sum below the coin).
int draw(const float* probabilities, int n, double coin);
// The action `choice` takes from a state's n probabilities: greedy the argmax, sample a draw
// with the coin of (episode seed, step). What LearnedPolicy acts by, and raygate.evaluate.
int choose_action(const float* probabilities, int n, ActionChoice choice, uint64_t episode_seed, int step);

}  // namespace raygate::train
