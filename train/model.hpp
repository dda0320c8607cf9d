#pragma once
// The paper's imitation-learning networks (Chaplot et al., AAAI 2018), Concat and
// Gated-Attention, on our layers. Shapes at the default 3x168x300 input:
//   frames [B,3,168,300] -> conv1 128x8x8/4 +ReLU [B,41,74,128] -> conv2 64x4x4/2 +ReLU
//   [B,19,36,64] -> conv3 64x4x4/2 +ReLU [B,8,17,64] -> flatten C,H,W [B,8704]
//   instruction tokens -> embedding [L,32] -> GRU 256, last state [B,256]
//   GA:     attention = sigmoid(Linear 256->64) [B,64]; each a[c] scales map c -> [B,8704]
//   Concat: [flatten, instruction] -> [B,8960]
//   -> fc Linear 512 + ReLU -> policy Linear 3 = logits [B,3] -> softmax = probabilities.
// Parameters are named and shaped as the equivalent PyTorch module's state_dict (conv1.weight
// [128,3,8,8], gru.weight_ih_l0 [768,32], fc.weight [512, 8704|8960], ...); feature maps run
// channels-last inside, but every tensor a user sees is in PyTorch's layout.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "train/gated_encoder.hpp"
#include "train/loss.hpp"
#include "train/model_kind.hpp"
#include "train/nn/conv2d.hpp"
#include "train/nn/linear.hpp"
#include "train/nn/parameter.hpp"
#include "train/rmsprop.hpp"

namespace raygate::train {

struct ModelConfig {
  ModelKind kind = ModelKind::gated_attention;
  int height = 168, width = 300;  // input frames 3 x height x width
  int vocabulary = 17;            // data/vocabulary.txt
  int embedding = 32;             // word embedding size (the original code's)
  int hidden = 256;               // GRU size = instruction vector
  int fc = 512;                   // policy hidden layer
  int actions = 3;                // turn left, turn right, move forward
  // Throws one clear line for a size that cannot work (e.g. an image smaller than the convs need).
  void validate() const;
  std::string to_json() const;
};

// One row of the model's summary: a layer, its output shape (per sample) and parameters.
struct LayerSummary {
  std::string layer, output;
  std::vector<std::string> parameters;
};

template <class T>
class Network {
 public:
  explicit Network(const ModelConfig& config, uint64_t seed = 1);

  const ModelConfig& config() const { return config_; }
  ModelKind kind() const { return config_.kind; }
  // Redraws every weight with PyTorch's default initialisations from `seed`.
  void initialise(uint64_t seed);
  // Every parameter in state_dict order (pointers stay valid for the model's lifetime).
  std::vector<nn::Parameter<T>*> parameters();
  std::vector<const nn::Parameter<T>*> parameters() const;
  nn::Parameter<T>& parameter(const std::string& name);  // throws for an unknown name
  size_t parameter_count() const;
  std::vector<LayerSummary> summary() const;
  const nn::Conv2dShape& conv_shape(int i) const;  // i = 0, 1, 2
  int feature_size() const;                         // C*H*W of conv3's output (8704)

  // Forward pass for B = instructions.size() samples. frames: [B,3,H,W] (chw) or [B,H,W,3]
  // (hwc), floats in [0,1]; instructions: B lists of token ids. Keeps what backward needs
  // (with hwc the frames are read again by backward: keep them alive until then).
  // frame_of, when not empty, has one entry per sample: the frame (index into `frames`) it
  // shows, so that several instructions can share one frame. The convolutions then run once
  // per frame and their gradient is the sum over the frame's samples: the frame's
  // instructions cost little more than one (fc and the heads per sample).
  void forward(const T* frames, const std::vector<std::vector<int>>& instructions,
               FrameLayout layout = FrameLayout::chw, const std::vector<int>& frame_of = {});
  int batch() const { return batch_; }
  int frames() const { return frames_; }  // frames through the convolutions in the last forward
  const T* logits() const { return logits_.data(); }              // [B, actions]
  const T* probabilities() const { return probabilities_.data(); }  // [B, actions]
  const T* attention() const;  // GA: [B, 64] sigmoid gates; Concat: nullptr
  const T* instruction_vectors() const { return encoder_.instruction_vectors(); }  // [B, hidden]

  // After forward: the loss against the oracle's actions [B]; adds dL/dθ to every grad.
  double backward(const int* actions, LossKind loss);
  // After forward: backward from dL/dlogits [B, actions]; adds to every grad.
  void backward_logits(const T* d_logits);
  void zero_grad();

 private:
  ModelConfig config_;
  GatedEncoder<T> encoder_;  // conv1..3, embedding, gru, attention (GA)
  nn::Linear<T> fc_, policy_;

  int batch_ = 0, frames_ = 0;
  std::vector<T> hidden_, logits_, probabilities_;  // [B,512], [B,3], [B,3]
  // Gradients of the activations (same shapes as above; d_joined_ the encoder's output's).
  std::vector<T> d_joined_, d_hidden_, d_logits_, d_probabilities_;
};

using Model = Network<float>;

// One optimisation step: zero grads, forward, loss, backward, RMSProp update. Returns the loss.
double train_step(Model& model, RMSProp<float>& optimiser, const float* frames,
                  const std::vector<std::vector<int>>& instructions, const int* actions, LossKind loss,
                  FrameLayout layout = FrameLayout::chw, const std::vector<int>& frame_of = {});

}  // namespace raygate::train
