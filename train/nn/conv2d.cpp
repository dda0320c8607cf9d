#include "train/nn/conv2d.hpp"

#include <algorithm>
#include <stdexcept>

#include <omp.h>

#include "train/nn/gemm.hpp"
#include "train/nn/relu.hpp"
#include "train/nn/threads.hpp"

namespace raygate::train::nn {

void Conv2dShape::validate(const std::string& name) const {
  if (in_channels < 1 || out_channels < 1 || kernel < 1 || stride < 1)
    throw std::runtime_error(name + ": channels, kernel and stride must be positive");
  if (in_height < kernel || in_width < kernel)
    throw std::runtime_error(name + ": input " + std::to_string(in_height) + "x" + std::to_string(in_width) +
                             " is smaller than its " + std::to_string(kernel) + "x" + std::to_string(kernel) + " kernel");
}

template <class T>
Conv2d<T>::Conv2d(const std::string& name, const Conv2dShape& shape, bool relu)
    : weight(name + ".weight", {shape.out_channels, shape.in_channels, shape.kernel, shape.kernel}),
      bias(name + ".bias", {shape.out_channels}),
      shape_(shape),
      relu_(relu),
      packed_(static_cast<size_t>(shape.patch()) * shape.out_channels) {
  shape.validate(name);
}

template <class T>
void Conv2d<T>::pack_weight() {
  const int C = shape_.in_channels, Co = shape_.out_channels, k = shape_.kernel;
  for (int co = 0; co < Co; ++co)
    for (int c = 0; c < C; ++c)
      for (int kh = 0; kh < k; ++kh)
        for (int kw = 0; kw < k; ++kw)
          packed_[(static_cast<size_t>((kh * k + kw) * C + c)) * Co + co] = weight.value[((static_cast<size_t>(co) * C + c) * k + kh) * k + kw];
}

template <class T>
void Conv2d<T>::im2col(const T* in, T* col, int p0, int p1) const {
  const int Wo = shape_.out_width(), W = shape_.in_width, C = shape_.in_channels;
  const int k = shape_.kernel, s = shape_.stride, K = shape_.patch(), run = k * C;
  for (int p = p0; p < p1; ++p) {
    const int oh = p / Wo, ow = p % Wo;
    T* dst = col + static_cast<size_t>(p) * K;
    for (int kh = 0; kh < k; ++kh) {
      const T* src = in + (static_cast<size_t>(oh * s + kh) * W + ow * s) * C;
      std::copy(src, src + run, dst + kh * run);
    }
  }
}

template <class T>
void Conv2d<T>::col2im_add(const T* col, T* in) const {
  const int Ho = shape_.out_height(), Wo = shape_.out_width(), W = shape_.in_width, C = shape_.in_channels;
  const int k = shape_.kernel, s = shape_.stride, K = shape_.patch(), run = k * C;
  for (int oh = 0; oh < Ho; ++oh)
    for (int ow = 0; ow < Wo; ++ow) {
      const T* src = col + static_cast<size_t>(oh * Wo + ow) * K;
      for (int kh = 0; kh < k; ++kh) {
        T* dst = in + (static_cast<size_t>(oh * s + kh) * W + ow * s) * C;
        const T* row = src + kh * run;
        for (int i = 0; i < run; ++i) dst[i] += row[i];
      }
    }
}

template <class T>
std::vector<typename Conv2d<T>::Scratch>& Conv2d<T>::scratch(int workers, bool backward) {
  if (static_cast<int>(scratch_.size()) < workers) scratch_.resize(workers);
  const size_t col = static_cast<size_t>(shape_.positions()) * shape_.patch();
  for (int t = 0; t < workers; ++t) {
    Scratch& s = scratch_[t];
    s.col.resize(col);
    if (backward) {
      s.grad.resize(shape_.out_size());
      s.dweight.assign(packed_.size(), T(0));
      s.dbias.assign(shape_.out_channels, T(0));
    }
  }
  return scratch_;
}

template <class T>
void Conv2d<T>::forward_rows(const T* in, T* out, Scratch& s, int p0, int p1) const {
  const int K = shape_.patch(), Co = shape_.out_channels, rows = p1 - p0;
  if (rows <= 0) return;
  im2col(in, s.col.data(), p0, p1);
  T* y = out + static_cast<size_t>(p0) * Co;
  gemm(false, false, rows, Co, K, s.col.data() + static_cast<size_t>(p0) * K, K, packed_.data(), Co, y, Co, false);
  const T* b = bias.value.data();
  for (int p = 0; p < rows; ++p) {
    T* row = y + static_cast<size_t>(p) * Co;
    for (int co = 0; co < Co; ++co) row[co] += b[co];
    if (relu_) ReLU::forward(row, row, Co);
  }
}

template <class T>
void Conv2d<T>::forward(const T* in, T* out, int batch) {
  pack_weight();
  const int workers = threads();
  auto& sc = scratch(workers, false);
  const size_t is = shape_.in_size(), os = shape_.out_size();
  const int P = shape_.positions();
  if (batch >= workers) {  // whole samples per thread
#pragma omp parallel num_threads(workers) if (workers > 1)
    {
      const int t = omp_get_thread_num();  // the team may be smaller when nested
      const auto [b0, b1] = partition(batch, omp_get_num_threads(), t);
      for (int b = b0; b < b1; ++b) forward_rows(in + b * is, out + b * os, sc[t], 0, P);
    }
  } else {  // fewer samples than threads (small inference batches): split the positions
    for (int b = 0; b < batch; ++b) {
#pragma omp parallel num_threads(workers)
      {
        const int t = omp_get_thread_num();
        const auto [p0, p1] = partition(P, omp_get_num_threads(), t);
        forward_rows(in + b * is, out + b * os, sc[t], p0, p1);
      }
    }
  }
}

template <class T>
void Conv2d<T>::backward_sample(const T* in, const T* out, const T* dout, T* din, Scratch& s) const {
  const int P = shape_.positions(), K = shape_.patch(), Co = shape_.out_channels;
  const size_t n = shape_.out_size();
  T* g = s.grad.data();  // dL/d(pre-activation) [P, Co]
  if (relu_) ReLU::mask(out, dout, g, n);
  else std::copy(dout, dout + n, g);
  for (int p = 0; p < P; ++p)
    for (int co = 0; co < Co; ++co) s.dbias[co] += g[static_cast<size_t>(p) * Co + co];
  im2col(in, s.col.data(), 0, P);
  gemm(true, false, K, Co, P, s.col.data(), K, g, Co, s.dweight.data(), Co, true);  // dWp += col^T g
  if (din) {
    s.dcol.resize(static_cast<size_t>(P) * K);
    gemm(false, true, P, K, Co, g, Co, packed_.data(), Co, s.dcol.data(), K, false);  // dcol = g Wp^T
    col2im_add(s.dcol.data(), din);
  }
}

template <class T>
void Conv2d<T>::backward(const T* in, const T* out, const T* dout, T* din, int batch) {
  const int workers = std::max(1, std::min(threads(), batch));
  auto& sc = scratch(workers, true);
  const size_t is = shape_.in_size(), os = shape_.out_size();
  if (workers == 1) {
    for (int b = 0; b < batch; ++b) backward_sample(in + b * is, out + b * os, dout + b * os, din ? din + b * is : nullptr, sc[0]);
  } else {
#pragma omp parallel num_threads(workers)
    {
      const int t = omp_get_thread_num();
      const auto [b0, b1] = partition(batch, omp_get_num_threads(), t);
      for (int b = b0; b < b1; ++b) backward_sample(in + b * is, out + b * os, dout + b * os, din ? din + b * is : nullptr, sc[t]);
    }
  }
  // Reduce in thread order, unpacking [K, Co] into PyTorch's [Co, C, k, k].
  const int C = shape_.in_channels, Co = shape_.out_channels, k = shape_.kernel;
  for (int t = 0; t < workers; ++t) {
    const Scratch& s = sc[t];
    for (int co = 0; co < Co; ++co) {
      bias.grad[co] += s.dbias[co];
      for (int c = 0; c < C; ++c)
        for (int kh = 0; kh < k; ++kh)
          for (int kw = 0; kw < k; ++kw)
            weight.grad[((static_cast<size_t>(co) * C + c) * k + kh) * k + kw] += s.dweight[(static_cast<size_t>((kh * k + kw) * C + c)) * Co + co];
    }
  }
}

template class Conv2d<float>;
template class Conv2d<double>;

}  // namespace raygate::train::nn
