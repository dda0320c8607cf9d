#pragma once
// LSTM cell in PyTorch's formulation (nn.LSTMCell, gates stacked i, f, g, o):
//   [i, f, g, o] = x W_ih^T + b_ih + h W_hh^T + b_hh
//   i, f, o = sigmoid(.)    g = tanh(.)    c' = f * c + i * g    h' = o * tanh(c')
// Parameters "name.weight_ih" [4H, In], "name.weight_hh" [4H, H], "name.bias_ih" [4H],
// "name.bias_hh" [4H]. One time step for a batch of rows at a time; the caller keeps every
// step's inputs, states and cache, and runs backward over the steps in reverse (backprop
// through time), carrying dL/dh and dL/dc from each step to the one before.
#include <string>
#include <vector>

#include "train/nn/parameter.hpp"

namespace raygate::train::nn {

template <class T>
class LSTMCell {
 public:
  LSTMCell(const std::string& name, int in, int hidden);

  int in() const { return in_; }
  int hidden() const { return hidden_; }
  // Values the backward needs per row: i, f, g, o and tanh(c'), [rows, 5H].
  size_t cache_size(int rows) const { return static_cast<size_t>(rows) * 5 * hidden_; }
  Parameter<T> weight_ih, weight_hh, bias_ih, bias_hh;

  // One step: x [B, In], the previous state h, c [B, H] (null: zero, an episode's first step)
  // -> h_out, c_out [B, H] (overwritten; must not alias h, c) and cache [cache_size(B)].
  void forward(const T* x, const T* h, const T* c, T* h_out, T* c_out, T* cache, int batch);
  // The same step backwards, from its x, h, c and cache (as given to forward) and
  //   dh_out [B, H]: dL/dh' in full (this step's own use of h' plus what the next step carried),
  //   dc_out [B, H]: dL/dc' carried from the next step (zeros at an episode's last step).
  // Parameter grads +=; dx [B, In], dh [B, H], dc [B, H] += unless null (dh, dc: the gradient
  // carried to the previous step; h and c null means a zero state, which needs none).
  void backward(const T* x, const T* h, const T* c, const T* cache, const T* dh_out, const T* dc_out, T* dx, T* dh,
                T* dc, int batch);

 private:
  int in_, hidden_;
  std::vector<T> gates_;  // scratch [B, 4H]: pre-activations, then their gradients
};

}  // namespace raygate::train::nn
