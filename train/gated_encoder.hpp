#pragma once
// The part the paper's networks share (Network<T>, RecurrentNetwork<T>): frames through
// conv1 128x8x8/4, conv2 64x4x4/2, conv3 64x4x4/2 (+ReLU each, channels-last inside),
// flattened C,H,W; instructions through embedding + GRU (last state); then per row either the
// Gated-Attention product (sigmoid(Linear hidden->64) scales each conv3 map) or the Concat
// join [features, instruction]. Its parameters are the first of both networks' state_dicts:
// conv1..3, embedding, gru.*_l0, attention (GA only).
#include <vector>

#include "generator/random.hpp"
#include "train/nn/conv2d.hpp"
#include "train/nn/embedding.hpp"
#include "train/nn/gru.hpp"
#include "train/nn/linear.hpp"
#include "train/nn/parameter.hpp"

namespace raygate::train {

// How frames are laid out in memory: PyTorch's [B,3,H,W] or the dataset's [B,H,W,3].
enum class FrameLayout { chw, hwc };

struct EncoderShape {
  int height, width;               // input frames 3 x height x width
  int vocabulary, embedding, hidden;
  bool gated;                      // Gated-Attention, or Concat
  // Repeated instructions of a pass through the GRU once. Off, each is encoded on its own
  // (the recurrent network's training stays bit-for-bit what it was).
  bool share_repeats;
};

template <class T>
class GatedEncoder {
 public:
  static constexpr int kGates = 64;  // GA gates = conv3's channels

  explicit GatedEncoder(const EncoderShape& shape);

  // The first draws from a network's initialisation stream, in state_dict order.
  void initialise(Random& rng);
  std::vector<nn::Parameter<T>*> parameters();  // state_dict order
  const nn::Conv2d<T>& conv(int i) const;       // i = 0, 1, 2
  const nn::Embedding<T>& embedding() const { return embedding_; }
  const nn::GRU<T>& gru() const { return gru_; }
  const nn::Linear<T>& attention() const { return attention_; }
  int feature_size() const;  // C*H*W of conv3's output
  int output_size() const;   // per row: feature_size(), plus hidden for Concat

  // Rows r = 0..R-1, R = frame_of.size() (or frames when empty): row r shows frame frame_of[r]
  // (else r) and follows instruction instruction_of[r] (else r; Concat needs one instruction
  // per row). Frames: [frames,3,H,W] or [frames,H,W,3], kept by reference for backward when
  // hwc. Instructions are checked (and encoded) before the convolutions run.
  void forward(const T* frames, int frames_count, FrameLayout layout,
               const std::vector<std::vector<int>>& instructions, const std::vector<int>& frame_of,
               const std::vector<int>& instruction_of);
  int rows() const { return rows_; }
  const T* output() const { return output_.data(); }           // [R, output_size()]
  const T* gates() const { return gates_.data(); }             // GA: [instructions, 64]
  const T* instruction_vectors() const { return instruction_.data(); }  // [instructions, hidden]

  // From dL/doutput [R, output_size()]: adds dL/dθ to the encoder's grads. A frame's gradient
  // is the sum over its rows, an instruction's over its rows.
  void backward(const T* d_output);

 private:
  void encode_instructions(const std::vector<std::vector<int>>& instructions);

  EncoderShape shape_;
  nn::Conv2d<T> conv1_, conv2_, conv3_;
  nn::Embedding<T> embedding_;
  nn::GRU<T> gru_;
  nn::Linear<T> attention_;  // GA only

  int rows_ = 0, frames_ = 0, instructions_ = 0;
  std::vector<int> frame_of_, instruction_of_;  // as given to forward; empty: identity
  const T* input_ = nullptr;     // [frames,H,W,3] used by conv1 (frames_hwc_ or the caller's)
  std::vector<T> frames_hwc_;
  std::vector<T> a1_, a2_, a3_;  // conv outputs, channels-last
  std::vector<T> frame_features_;  // [frames, C, P] flattened conv3 output, when frames are shared
  std::vector<T> features_;        // [R, C, P] each row's frame's
  std::vector<T> attention_logits_, gates_;  // [instructions, 64]
  std::vector<T> row_gates_;                 // [R, 64] each row's instruction's, when not one each
  std::vector<T> output_;
  std::vector<T> instruction_;               // [instructions, hidden]
  // The GRU's sequences, their words one after another; each instruction's sequence.
  std::vector<int> sequence_of_, tokens_, lengths_, last_;
  std::vector<T> words_, states_, caches_;   // [N,E], [N,H], [N,4H]
  std::vector<T> d_frame_features_, d_features_, d_row_gates_, d_gates_, d_attention_logits_, d_instruction_,
      d_a1_, d_a2_, d_a3_, d_states_, d_words_;
};

}  // namespace raygate::train
