#pragma once
// Linear (PyTorch's nn.Linear): x [B, In] -> y [B, Out] = x W^T + b, W [Out, In] ("name.weight"),
// b [Out] ("name.bias"), ReLU fused when asked. One GEMM over the batch, its outputs split
// across threads.
#include <string>
#include <vector>

#include "train/nn/parameter.hpp"

namespace raygate::train::nn {

template <class T>
class Linear {
 public:
  Linear(const std::string& name, int in, int out, bool relu);

  int in() const { return in_; }
  int out() const { return out_; }
  Parameter<T> weight;  // [Out, In]
  Parameter<T> bias;    // [Out]

  // x [B, In] -> y [B, Out] (overwritten).
  void forward(const T* x, T* y, int batch) const;
  // From the forward's x, y and dy [B, Out]: weight.grad, bias.grad +=; dx [B, In] += unless null.
  void backward(const T* x, const T* y, const T* dy, T* dx, int batch);

 private:
  int in_, out_;
  bool relu_;
  std::vector<T> grad_;  // dL/d(pre-activation) [B, Out]
};

}  // namespace raygate::train::nn
