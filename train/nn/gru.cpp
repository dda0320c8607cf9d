#include "train/nn/gru.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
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
int GRU<T>::arrange(const std::vector<int>& lengths) {
  if (lengths.empty()) throw std::runtime_error("GRU: no sequences");
  const int S = static_cast<int>(lengths.size());
  offset_.resize(S);
  int rows = 0;
  for (int s = 0; s < S; ++s) {
    if (lengths[s] < 1) throw std::runtime_error("GRU: an instruction needs at least one word");
    offset_[s] = rows;
    rows += lengths[s];
  }
  order_.resize(S);
  std::iota(order_.begin(), order_.end(), 0);
  std::stable_sort(order_.begin(), order_.end(), [&](int a, int b) { return lengths[a] > lengths[b]; });
  return rows;
}

template <class T>
int GRU<T>::running_at(int step, const std::vector<int>& lengths) const {
  int n = 0;
  while (n < static_cast<int>(order_.size()) && lengths[order_[n]] > step) ++n;
  return n;
}

template <class T>
void GRU<T>::forward(const T* x, const std::vector<int>& lengths, T* h, T* cache) {
  const int H = hidden_, N = arrange(lengths), S = static_cast<int>(lengths.size());
  // Input side for every row at once: gi [N, 3H] = x W_ih^T + b_ih.
  gi_.resize(static_cast<size_t>(N) * 3 * H);
  gemm(false, true, N, 3 * H, in_, x, in_, weight_ih.value.data(), in_, gi_.data(), 3 * H, false);
  for (int r = 0; r < N; ++r)
    for (int g = 0; g < 3 * H; ++g) gi_[static_cast<size_t>(r) * 3 * H + g] += bias_ih.value[g];
  step_.assign(static_cast<size_t>(S) * 3 * H, T(0));
  slot_.assign(static_cast<size_t>(S) * H, T(0));  // h0 of every sequence
  for (int t = 0, n; (n = running_at(t, lengths)) > 0; ++t) {
    // W_hh h of every running sequence (h0 = 0 gives 0, as step_ already holds).
    if (t > 0) gemm(false, true, n, 3 * H, H, slot_.data(), H, weight_hh.value.data(), H, step_.data(), 3 * H, false);
    for (int i = 0; i < n; ++i) {
      const size_t r = static_cast<size_t>(offset_[order_[i]] + t);
      const T* g = gi_.data() + r * 3 * H;
      const T* gh = step_.data() + static_cast<size_t>(i) * 3 * H;
      T* hp = slot_.data() + static_cast<size_t>(i) * H;
      T* c = cache + r * 4 * H;  // r, z, n, hn
      T* ht = h + r * H;
      for (int j = 0; j < H; ++j) {
        const T rg = T(1) / (T(1) + std::exp(-(g[j] + gh[j] + bias_hh.value[j])));
        const T z = T(1) / (T(1) + std::exp(-(g[H + j] + gh[H + j] + bias_hh.value[H + j])));
        const T hn = gh[2 * H + j] + bias_hh.value[2 * H + j];
        const T nn = std::tanh(g[2 * H + j] + rg * hn);
        c[j] = rg, c[H + j] = z, c[2 * H + j] = nn, c[3 * H + j] = hn;
        ht[j] = (T(1) - z) * nn + z * hp[j];
      }
      std::copy(ht, ht + H, hp);
    }
  }
}

template <class T>
void GRU<T>::backward(const T* x, const std::vector<int>& lengths, const T* h, const T* cache, const T* dh, T* dx) {
  const int H = hidden_, N = arrange(lengths), S = static_cast<int>(lengths.size());
  const size_t n3 = static_cast<size_t>(N) * 3 * H;
  gi_.resize(n3);  // every row is written below
  gh_.resize(n3);
  hprev_.assign(static_cast<size_t>(N) * H, T(0));
  step_.resize(static_cast<size_t>(S) * 3 * H);
  slot_.assign(static_cast<size_t>(S) * H, T(0));  // the gradient carried to the previous state
  const int longest = lengths[order_[0]];
  for (int t = longest - 1; t >= 0; --t) {
    const int n = running_at(t, lengths);
    for (int i = 0; i < n; ++i) {
      const size_t r = static_cast<size_t>(offset_[order_[i]] + t);
      const T* c = cache + r * 4 * H;
      const T* hp = t ? h + (r - 1) * H : nullptr;
      T* gi = gi_.data() + r * 3 * H;
      T* gh = gh_.data() + r * 3 * H;
      T* carry = slot_.data() + static_cast<size_t>(i) * H;
      for (int j = 0; j < H; ++j) {
        const T rg = c[j], z = c[H + j], nn = c[2 * H + j], hn = c[3 * H + j];
        const T hpj = hp ? hp[j] : T(0);
        const T d = dh[r * H + j] + carry[j];
        const T dn = d * (T(1) - z), dz = d * (hpj - nn);
        const T dan = dn * (T(1) - nn * nn);
        const T dar = dan * hn * rg * (T(1) - rg), daz = dz * z * (T(1) - z);
        gi[j] = dar, gi[H + j] = daz, gi[2 * H + j] = dan;
        gh[j] = dar, gh[H + j] = daz, gh[2 * H + j] = dan * rg;
        carry[j] = d * z;  // the direct path h -> h'
        if (hp) hprev_[r * H + j] = hpj;
      }
      std::copy(gh, gh + 3 * H, step_.data() + static_cast<size_t>(i) * 3 * H);
    }
    gemm(false, false, n, H, 3 * H, step_.data(), 3 * H, weight_hh.value.data(), H, slot_.data(), H, true);  // += gh W_hh
  }
  const T *gi = gi_.data(), *gh = gh_.data();
  gemm(true, false, 3 * H, in_, N, gi, 3 * H, x, in_, weight_ih.grad.data(), in_, true);
  gemm(true, false, 3 * H, H, N, gh, 3 * H, hprev_.data(), H, weight_hh.grad.data(), H, true);
  for (int r = 0; r < N; ++r)
    for (int g = 0; g < 3 * H; ++g) {
      bias_ih.grad[g] += gi[static_cast<size_t>(r) * 3 * H + g];
      bias_hh.grad[g] += gh[static_cast<size_t>(r) * 3 * H + g];
    }
  if (dx) gemm(false, false, N, in_, 3 * H, gi, 3 * H, weight_ih.value.data(), in_, dx, in_, true);
}

template class GRU<float>;
template class GRU<double>;

}  // namespace raygate::train::nn
