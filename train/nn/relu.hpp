#pragma once
// ReLU: y = max(x, 0), elementwise over n values. Conv2d and Linear fuse it on their own
// output (in cache) by calling these on each sample's block.
#include <cstddef>

namespace raygate::train::nn {

struct ReLU {
  // y [n] = max(x [n], 0); y may equal x (in place).
  template <class T>
  static void forward(const T* x, T* y, size_t n) {
    for (size_t i = 0; i < n; ++i) y[i] = x[i] > T(0) ? x[i] : T(0);
  }
  // dx [n] += dy where the output was positive (the derivative at 0 is taken as 0, as PyTorch).
  template <class T>
  static void backward(const T* y, const T* dy, T* dx, size_t n) {
    for (size_t i = 0; i < n; ++i) dx[i] += y[i] > T(0) ? dy[i] : T(0);
  }
  // g [n] = dy masked by y > 0 (overwrites; the fused layers' pre-activation gradient).
  template <class T>
  static void mask(const T* y, const T* dy, T* g, size_t n) {
    for (size_t i = 0; i < n; ++i) g[i] = y[i] > T(0) ? dy[i] : T(0);
  }
};

}  // namespace raygate::train::nn
