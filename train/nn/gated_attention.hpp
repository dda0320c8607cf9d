#pragma once
// The Gated-Attention product (Chaplot et al.): each attention value a[c] scales the whole
// feature map c: y [B, C, P] = x [B, C, P] * a [B, C] (broadcast over the P = H*W positions).
#include <cstddef>

namespace raygate::train::nn {

struct GatedAttention {
  template <class T>
  static void forward(const T* x, const T* a, T* y, int batch, int channels, int positions) {
    for (int b = 0; b < batch; ++b)
      for (int c = 0; c < channels; ++c) {
        const size_t o = (static_cast<size_t>(b) * channels + c) * positions;
        const T g = a[static_cast<size_t>(b) * channels + c];
        for (int p = 0; p < positions; ++p) y[o + p] = x[o + p] * g;
      }
  }
  // dx += dy * a;  da [B, C] += sum over positions of dy * x.
  template <class T>
  static void backward(const T* x, const T* a, const T* dy, T* dx, T* da, int batch, int channels,
                       int positions) {
    for (int b = 0; b < batch; ++b)
      for (int c = 0; c < channels; ++c) {
        const size_t o = (static_cast<size_t>(b) * channels + c) * positions;
        const size_t bc = static_cast<size_t>(b) * channels + c;
        const T g = a[bc];
        T sum(0);
        for (int p = 0; p < positions; ++p) {
          dx[o + p] += dy[o + p] * g;
          sum += dy[o + p] * x[o + p];
        }
        da[bc] += sum;
      }
  }
};

}  // namespace raygate::train::nn
