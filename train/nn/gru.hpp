#pragma once
// One-layer GRU in PyTorch's formulation (nn.GRU, gates stacked r, z, n):
//   r = s(W_ir x + b_ir + W_hr h + b_hr)      z = s(W_iz x + b_iz + W_hz h + b_hz)
//   n = tanh(W_in x + b_in + r * (W_hn h + b_hn))      h' = (1 - z) * n + z * h,   h0 = 0
// Parameters "name.weight_ih_l0" [3H, In], "name.weight_hh_l0" [3H, H], "name.bias_ih_l0" [3H],
// "name.bias_hh_l0" [3H]. One sequence at a time: x [L, In] -> states h [L, H]; the model
// runs it once per distinct instruction of a batch. Backward is backprop through time.
#include <string>
#include <vector>

#include "train/nn/parameter.hpp"

namespace raygate::train::nn {

template <class T>
class GRU {
 public:
  GRU(const std::string& name, int in, int hidden);

  int in() const { return in_; }
  int hidden() const { return hidden_; }
  // Values the backward needs per step: r, z, n and W_hn h + b_hn, [L, 4H].
  size_t cache_size(int length) const { return static_cast<size_t>(length) * 4 * hidden_; }
  Parameter<T> weight_ih, weight_hh, bias_ih, bias_hh;

  // x [L, In] -> h [L, H] (every step's state; h[L-1] is the last), cache [cache_size(L)].
  void forward(const T* x, int length, T* h, T* cache);
  // dh [L, H]: upstream gradient of every state (zeros but the last, for a last-state
  // encoder). Parameter grads +=; dx [L, In] += unless null.
  void backward(const T* x, int length, const T* h, const T* cache, const T* dh, T* dx);

 private:
  int in_, hidden_;
  std::vector<T> gi_, gh_, hprev_, carry_;  // scratch
};

}  // namespace raygate::train::nn
