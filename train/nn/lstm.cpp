#include "train/nn/lstm.hpp"

#include <cmath>
#include <stdexcept>

#include "train/nn/gemm.hpp"

namespace raygate::train::nn {

template <class T>
LSTMCell<T>::LSTMCell(const std::string& name, int in, int hidden)
    : weight_ih(name + ".weight_ih", {4 * hidden, in}),
      weight_hh(name + ".weight_hh", {4 * hidden, hidden}),
      bias_ih(name + ".bias_ih", {4 * hidden}),
      bias_hh(name + ".bias_hh", {4 * hidden}),
      in_(in),
      hidden_(hidden) {
  if (in < 1 || hidden < 1) throw std::runtime_error(name + ": sizes must be positive");
}

template <class T>
void LSTMCell<T>::forward(const T* x, const T* h, const T* c, T* h_out, T* c_out, T* cache, int batch) {
  if (batch < 1) return;
  const int H = hidden_, G = 4 * H;
  gates_.resize(static_cast<size_t>(batch) * G);
  T* a = gates_.data();
  gemm(false, true, batch, G, in_, x, in_, weight_ih.value.data(), in_, a, G, false);
  if (h) gemm(false, true, batch, G, H, h, H, weight_hh.value.data(), H, a, G, true);
  for (int b = 0; b < batch; ++b) {
    T* row = a + static_cast<size_t>(b) * G;
    T* k = cache + static_cast<size_t>(b) * 5 * H;  // i, f, g, o, tanh(c')
    for (int j = 0; j < H; ++j) {
      const auto pre = [&](int gate) { return row[gate * H + j] + bias_ih.value[gate * H + j] + bias_hh.value[gate * H + j]; };
      const T i = T(1) / (T(1) + std::exp(-pre(0)));
      const T f = T(1) / (T(1) + std::exp(-pre(1)));
      const T g = std::tanh(pre(2));
      const T o = T(1) / (T(1) + std::exp(-pre(3)));
      const T cp = c ? c[static_cast<size_t>(b) * H + j] : T(0);
      const T cn = f * cp + i * g, tc = std::tanh(cn);
      k[j] = i, k[H + j] = f, k[2 * H + j] = g, k[3 * H + j] = o, k[4 * H + j] = tc;
      c_out[static_cast<size_t>(b) * H + j] = cn;
      h_out[static_cast<size_t>(b) * H + j] = o * tc;
    }
  }
}

template <class T>
void LSTMCell<T>::backward(const T* x, const T* h, const T* c, const T* cache, const T* dh_out, const T* dc_out,
                           T* dx, T* dh, T* dc, int batch) {
  if (batch < 1) return;
  const int H = hidden_, G = 4 * H;
  gates_.resize(static_cast<size_t>(batch) * G);
  T* da = gates_.data();  // dL/d(pre-activation) of each gate
  for (int b = 0; b < batch; ++b) {
    const T* k = cache + static_cast<size_t>(b) * 5 * H;
    T* row = da + static_cast<size_t>(b) * G;
    for (int j = 0; j < H; ++j) {
      const size_t e = static_cast<size_t>(b) * H + j;
      const T i = k[j], f = k[H + j], g = k[2 * H + j], o = k[3 * H + j], tc = k[4 * H + j];
      const T dhn = dh_out[e];
      // dL/dc' in full: through h' = o tanh(c') and what the next step's c carried back.
      const T dcn = dc_out[e] + dhn * o * (T(1) - tc * tc);
      const T cp = c ? c[e] : T(0);
      row[j] = dcn * g * i * (T(1) - i);
      row[H + j] = dcn * cp * f * (T(1) - f);
      row[2 * H + j] = dcn * i * (T(1) - g * g);
      row[3 * H + j] = dhn * tc * o * (T(1) - o);
      if (dc && c) dc[e] += dcn * f;
    }
  }
  gemm(true, false, G, in_, batch, da, G, x, in_, weight_ih.grad.data(), in_, true);  // dW_ih += da^T x
  if (h) gemm(true, false, G, H, batch, da, G, h, H, weight_hh.grad.data(), H, true);  // dW_hh += da^T h
  for (int b = 0; b < batch; ++b)
    for (int q = 0; q < G; ++q) {
      const T v = da[static_cast<size_t>(b) * G + q];
      bias_ih.grad[q] += v;
      bias_hh.grad[q] += v;
    }
  if (dx) gemm(false, false, batch, in_, G, da, G, weight_ih.value.data(), in_, dx, in_, true);  // dx += da W_ih
  if (dh && h) gemm(false, false, batch, H, G, da, G, weight_hh.value.data(), H, dh, H, true);   // dh += da W_hh
}

template class LSTMCell<float>;
template class LSTMCell<double>;

}  // namespace raygate::train::nn
