#pragma once
// One-layer GRU in PyTorch's formulation (nn.GRU, gates stacked r, z, n):
//   r = s(W_ir x + b_ir + W_hr h + b_hr)      z = s(W_iz x + b_iz + W_hz h + b_hz)
//   n = tanh(W_in x + b_in + r * (W_hn h + b_hn))      h' = (1 - z) * n + z * h,   h0 = 0
// Parameters "name.weight_ih_l0" [3H, In], "name.weight_hh_l0" [3H, H], "name.bias_ih_l0" [3H],
// "name.bias_hh_l0" [3H]. Several sequences at once (the model's distinct instructions), stored
// one after another: sequence s is rows offset_s .. offset_s + length_s - 1 of x [N, In] and of
// the states h [N, H]. They advance in step, so each step's recurrent product is one GEMM over
// the sequences still running instead of one matrix-vector product per sequence. Backward is
// backprop through time.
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
  // Values the backward needs per row: r, z, n and W_hn h + b_hn, [N, 4H].
  size_t cache_size(int rows) const { return static_cast<size_t>(rows) * 4 * hidden_; }
  Parameter<T> weight_ih, weight_hh, bias_ih, bias_hh;

  // x [N, In] -> h [N, H] (every step's state; a sequence's last row is its encoding),
  // cache [cache_size(N)]; N is the sum of `lengths` (each at least 1).
  void forward(const T* x, const std::vector<int>& lengths, T* h, T* cache);
  // dh [N, H]: upstream gradient of every state (zeros but the last rows, for a last-state
  // encoder). Parameter grads +=; dx [N, In] += unless null.
  void backward(const T* x, const std::vector<int>& lengths, const T* h, const T* cache, const T* dh, T* dx);

 private:
  // Sequences longest first (so the ones running at a step are a prefix) and their first rows.
  int arrange(const std::vector<int>& lengths);
  int running_at(int step, const std::vector<int>& lengths) const;

  int in_, hidden_;
  std::vector<int> order_, offset_;
  // Scratch: gi_, gh_ [N, 3H]; step_ [S, 3H] and slot_ [S, H] (one row per running
  // sequence: the recurrent product, and the state or the carried gradient); hprev_ [N, H].
  std::vector<T> gi_, gh_, step_, slot_, hprev_;
};

}  // namespace raygate::train::nn
