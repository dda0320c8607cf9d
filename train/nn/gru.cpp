#include "train/nn/gru.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "train/nn/gemm.hpp"

namespace raygate::train::nn {

template <class T>
GRU<T>::GRU(const std::string& name, int in, int hidden)
    : weight_ih(name + ".weight_ih_l0", {3 * hidden, in}),
      weight_hh(name + ".weight_hh_l0", {3 * hidden, hidden}),
      bias_ih(name + ".bias_ih_l0", {3 * hidden}),
      bias_hh(name + ".bias_hh_l0", {3 * hidden}),
      in_(in),
      hidden_(hidden) {
  if (in < 1 || hidden < 1) throw std::runtime_error(name + ": sizes must be positive");
}

template <class T>
void GRU<T>::forward(const T* x, int length, T* h, T* cache) {
  const int H = hidden_;
  if (length < 1) throw std::runtime_error("GRU: an instruction needs at least one word");
  // Input side for every step at once: gi [L, 3H] = x W_ih^T + b_ih.
  gi_.resize(static_cast<size_t>(length) * 3 * H);
  gemm(false, true, length, 3 * H, in_, x, in_, weight_ih.value.data(), in_, gi_.data(), 3 * H, false);
  for (int t = 0; t < length; ++t)
    for (int g = 0; g < 3 * H; ++g) gi_[static_cast<size_t>(t) * 3 * H + g] += bias_ih.value[g];
  gh_.resize(3 * H);
  hprev_.assign(H, T(0));  // h0
  T* gh = gh_.data();
  for (int t = 0; t < length; ++t) {
    const T* hp = t ? h + static_cast<size_t>(t - 1) * H : hprev_.data();
    gemm(false, false, 3 * H, 1, H, weight_hh.value.data(), H, hp, 1, gh, 1, false);  // W_hh h
    const T* g = gi_.data() + static_cast<size_t>(t) * 3 * H;
    T* c = cache + static_cast<size_t>(t) * 4 * H;  // r, z, n, hn
    T* ht = h + static_cast<size_t>(t) * H;
    for (int j = 0; j < H; ++j) {
      const T r = T(1) / (T(1) + std::exp(-(g[j] + gh[j] + bias_hh.value[j])));
      const T z = T(1) / (T(1) + std::exp(-(g[H + j] + gh[H + j] + bias_hh.value[H + j])));
      const T hn = gh[2 * H + j] + bias_hh.value[2 * H + j];
      const T n = std::tanh(g[2 * H + j] + r * hn);
      c[j] = r, c[H + j] = z, c[2 * H + j] = n, c[3 * H + j] = hn;
      ht[j] = (T(1) - z) * n + z * hp[j];
    }
  }
}

template <class T>
void GRU<T>::backward(const T* x, int length, const T* h, const T* cache, const T* dh, T* dx) {
  const int H = hidden_;
  const size_t n3 = static_cast<size_t>(length) * 3 * H;
  gi_.assign(n3, T(0));
  gh_.assign(n3, T(0));
  hprev_.assign(static_cast<size_t>(length) * H, T(0));
  carry_.assign(H, T(0));
  for (int t = length - 1; t >= 0; --t) {
    const T* c = cache + static_cast<size_t>(t) * 4 * H;
    const T* hp = t ? h + static_cast<size_t>(t - 1) * H : nullptr;
    T* gi = gi_.data() + static_cast<size_t>(t) * 3 * H;
    T* gh = gh_.data() + static_cast<size_t>(t) * 3 * H;
    for (int j = 0; j < H; ++j) {
      const T r = c[j], z = c[H + j], n = c[2 * H + j], hn = c[3 * H + j];
      const T hpj = hp ? hp[j] : T(0);
      const T d = dh[static_cast<size_t>(t) * H + j] + carry_[j];
      const T dn = d * (T(1) - z), dz = d * (hpj - n);
      const T dan = dn * (T(1) - n * n);
      const T dar = dan * hn * r * (T(1) - r), daz = dz * z * (T(1) - z);
      gi[j] = dar, gi[H + j] = daz, gi[2 * H + j] = dan;
      gh[j] = dar, gh[H + j] = daz, gh[2 * H + j] = dan * r;
      carry_[j] = d * z;  // the direct path h -> h'
      if (hp) hprev_[static_cast<size_t>(t) * H + j] = hpj;
    }
    gemm(true, false, H, 1, 3 * H, weight_hh.value.data(), H, gh, 1, carry_.data(), 1, true);  // += W_hh^T gh
  }
  const T *gi = gi_.data(), *gh = gh_.data();
  gemm(true, false, 3 * H, in_, length, gi, 3 * H, x, in_, weight_ih.grad.data(), in_, true);
  gemm(true, false, 3 * H, H, length, gh, 3 * H, hprev_.data(), H, weight_hh.grad.data(), H, true);
  for (int t = 0; t < length; ++t)
    for (int g = 0; g < 3 * H; ++g) {
      bias_ih.grad[g] += gi[static_cast<size_t>(t) * 3 * H + g];
      bias_hh.grad[g] += gh[static_cast<size_t>(t) * 3 * H + g];
    }
  if (dx) gemm(false, false, length, in_, 3 * H, gi, 3 * H, weight_ih.value.data(), in_, dx, in_, true);
}

template class GRU<float>;
template class GRU<double>;

}  // namespace raygate::train::nn
