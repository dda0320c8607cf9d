#pragma once
// The paper's recurrent Gated-Attention network, after the authors' A3C_LSTM_GA module
// (Chaplot et al., AAAI 2018) without its value head, on our layers. Per step, at 3x168x300:
//   frame -> conv1/2/3 + ReLU, flatten C,H,W [8704]          (as Network<T>)
//   instruction -> embedding [L,32] -> GRU 256, last state    (once per episode)
//   attention = sigmoid(Linear 256->64), each a[c] scales map c -> [8704]
//   -> linear Linear 256 + ReLU -> lstm LSTMCell 256 (h, c carried from the episode's
//   previous step, zero at its first) -> [h, time_emb_layer(t)] [288] (t = step index 0..30)
//   -> actor_linear Linear 3 = logits -> softmax = probabilities.
// Parameters are named and shaped as that module's state_dict, the shared part as in
// Network<T>'s checkpoints: conv1..3, embedding, gru.*_l0, attention, time_emb_layer.weight
// [31,32], linear.weight [256,8704], lstm.weight_ih [1024,256], lstm.weight_hh [1024,256],
// lstm.bias_ih/bias_hh [1024], actor_linear.weight [3,288]. It loads into an nn.LSTMCell-based
// PyTorch module with strict=True (docs/checkpoint.md).
//
// Training runs on batches of whole episodes (backprop through time over each, at most
// max_steps + 1 steps); rollouts and evaluation step it with act(), which carries each
// episode's (h, c) between calls.
#include <cstdint>
#include <string>
#include <vector>

#include "train/gated_encoder.hpp"
#include "train/loss.hpp"
#include "train/model.hpp"
#include "train/nn/embedding.hpp"
#include "train/nn/linear.hpp"
#include "train/nn/lstm.hpp"
#include "train/nn/parameter.hpp"

namespace raygate::train {

struct RecurrentConfig {
  int height = 168, width = 300;  // input frames 3 x height x width
  int vocabulary = 17;            // data/vocabulary.txt
  int embedding = 32;             // word embedding size
  int hidden = 256;               // instruction GRU size
  int linear = 256;               // `linear` (features -> linear, ReLU): the LSTM's input
  int lstm = 256;                 // LSTM cell size
  int time_embedding = 32;        // width of the step index's embedding
  int max_steps = 30;             // step indices 0..max_steps (time_emb_layer has max_steps + 1 rows)
  int actions = 3;
  // Throws one clear line for a size that cannot work.
  void validate() const;
  std::string to_json() const;
};

// One episode's memory between act() calls. A default one is an episode's start: zero (h, c)
// and step index 0.
template <class T>
struct RecurrentState {
  std::vector<T> h, c;  // [lstm] each; empty: zero
  int step = 0;         // the index of the episode's next step
};

template <class T>
class RecurrentNetwork {
 public:
  explicit RecurrentNetwork(const RecurrentConfig& config, uint64_t seed = 1);

  const RecurrentConfig& config() const { return config_; }
  // Redraws every weight with PyTorch's default initialisations from `seed`.
  void initialise(uint64_t seed);
  // Every parameter in state_dict order (pointers stay valid for the network's lifetime).
  std::vector<nn::Parameter<T>*> parameters();
  std::vector<const nn::Parameter<T>*> parameters() const;
  nn::Parameter<T>& parameter(const std::string& name);  // throws for an unknown name
  size_t parameter_count() const;
  int feature_size() const;  // C*H*W of conv3's output (8704)

  // Forward over E = instructions.size() whole episodes: episode e has lengths[e] steps
  // (1..max_steps + 1), each (h, c) starts at zero. frames: one per step, episode after
  // episode ([N,3,H,W] chw or [N,H,W,3] hwc, floats in [0,1]; N = the sum of lengths), step t
  // of episode e being row offset(e) + t of every per-step output. Keeps what backward needs
  // (with hwc the frames are read again by backward: keep them alive until then).
  void forward(const T* frames, const std::vector<std::vector<int>>& instructions, const std::vector<int>& lengths,
               FrameLayout layout = FrameLayout::chw);
  int episodes() const { return episodes_; }
  int steps() const { return rows_; }                              // N, rows of the outputs
  const T* logits() const { return logits_.data(); }               // [N, actions]
  const T* probabilities() const { return probabilities_.data(); }  // [N, actions]
  const T* attention() const { return encoder_.gates(); }         // [E, 64] sigmoid gates per episode
  const T* hidden_states() const { return h_rows_.data(); }       // [N, lstm]: each step's h

  // After forward: the loss (mean over all N steps) against the oracle's actions [N]; adds
  // dL/dθ to every grad, back through time over each episode.
  double backward(const int* actions, LossKind loss);
  // After forward: backward from dL/dlogits [N, actions]; adds to every grad.
  void backward_logits(const T* d_logits);
  void zero_grad();

  // One step of E running episodes at once (rollouts, evaluation): frames [E,...] has each
  // episode's current frame, states[e] its memory, which is advanced (h, c replaced, step + 1).
  // logits()/probabilities() then hold [E, actions]. No backward follows an act().
  void act(const T* frames, const std::vector<std::vector<int>>& instructions, std::vector<RecurrentState<T>>& states,
           FrameLayout layout = FrameLayout::chw);

 private:
  // The forward of both: first[e] is episode e's first step index; initial (h, c) of the
  // episodes, [E, lstm] each, or null for zero.
  void run(const T* frames, const std::vector<std::vector<int>>& instructions, const std::vector<int>& lengths,
           const std::vector<int>& first, const T* h0, const T* c0, FrameLayout layout);
  void arrange(const std::vector<int>& lengths, const std::vector<int>& first);

  RecurrentConfig config_;
  GatedEncoder<T> encoder_;  // conv1..3, embedding, gru, attention
  nn::Embedding<T> time_emb_;
  nn::Linear<T> linear_;
  nn::LSTMCell<T> lstm_;
  nn::Linear<T> actor_;

  int episodes_ = 0, rows_ = 0;
  bool trainable_ = false;  // the last pass was forward() over whole episodes
  // Episode-major rows (step t of episode e is row offset_[e] + t) and the step-major order the
  // LSTM runs in: at step t the episodes still running (longest first, so a prefix) are
  // rows block_[t] .. block_[t] + running_[t] - 1 of the step-major buffers.
  std::vector<int> lengths_, offset_, order_, block_, running_, step_row_;  // step_row_: step-major -> row
  std::vector<int> time_;        // [N] each row's step index
  std::vector<int> episode_of_;  // [N] each row's episode
  std::vector<T> x_rows_;                                       // [N, linear] linear's output
  std::vector<T> xs_, hs_, cs_, h0s_, c0s_, cache_;             // step-major LSTM inputs, states, initial states, cache
  std::vector<T> h_rows_, time_rows_, head_, logits_, probabilities_;  // [N,lstm], [N,D], [N,lstm+D], [N,3], [N,3]
  // Gradients (d_joined_ the encoder's output's).
  std::vector<T> d_logits_, d_probabilities_, d_head_, d_h_rows_, d_time_rows_, d_hs_, d_xs_, d_x_rows_, carry_h_,
      carry_c_, next_h_, next_c_, d_joined_;
};

using RecurrentModel = RecurrentNetwork<float>;

}  // namespace raygate::train
