#pragma once
// Flatten a channels-last feature map the way PyTorch flattens an NCHW tensor:
// x [B, P = H*W, C] (HWC, as Conv2d produces) -> y [B, C, P] (C,H,W order, as fc.weight expects).
#include <cstddef>

namespace raygate::train::nn {

struct Flatten {
  template <class T>
  static void forward(const T* x, T* y, int batch, int positions, int channels) {
    const size_t n = static_cast<size_t>(positions) * channels;
    for (int b = 0; b < batch; ++b)
      for (int p = 0; p < positions; ++p)
        for (int c = 0; c < channels; ++c)
          y[b * n + static_cast<size_t>(c) * positions + p] = x[b * n + static_cast<size_t>(p) * channels + c];
  }
  // dx [B, P, C] += dy [B, C, P] transposed back.
  template <class T>
  static void backward(const T* dy, T* dx, int batch, int positions, int channels) {
    const size_t n = static_cast<size_t>(positions) * channels;
    for (int b = 0; b < batch; ++b)
      for (int p = 0; p < positions; ++p)
        for (int c = 0; c < channels; ++c)
          dx[b * n + static_cast<size_t>(p) * channels + c] += dy[b * n + static_cast<size_t>(c) * positions + p];
  }
};

}  // namespace raygate::train::nn
