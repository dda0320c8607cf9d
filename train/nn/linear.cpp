#include "train/nn/linear.hpp"

#include <algorithm>
#include <stdexcept>


#include <omp.h>

#include "train/nn/gemm.hpp"

#include "train/nn/relu.hpp"
#include "train/nn/threads.hpp"

namespace raygate::train::nn {

template <class T>
Linear<T>::Linear(const std::string& name, int in, int out, bool relu)
    : weight(name + ".weight", {out, in}), bias(name + ".bias", {out}), in_(in), out_(out), relu_(relu) {
  if (in < 1 || out < 1) throw std::runtime_error(name + ": sizes must be positive");
}

namespace {
// Threads for a product of this many multiply-adds: small ones are not worth a fork.
int workers_for(double macs) { return macs < 2e6 ? 1 : threads(); }
}  // namespace

// Each thread computes its own block of outputs with a single-threaded GEMM: one fork per
// product instead of Eigen's inner synchronisation (which stalls badly on a busy machine).
template <class T>
void Linear<T>::forward(const T* x, T* y, int batch) const {
  const T* w = weight.value.data();
  const int workers = workers_for(static_cast<double>(batch) * in_ * out_);
#pragma omp parallel num_threads(workers) if (workers > 1)
  {
    const auto [o0, o1] = partition(out_, omp_get_num_threads(), omp_get_thread_num());
    if (o1 > o0) {
      gemm(false, true, batch, o1 - o0, in_, x, in_, w + static_cast<size_t>(o0) * in_, in_, y + o0, out_, false);
      for (int b = 0; b < batch; ++b) {
        T* row = y + static_cast<size_t>(b) * out_;
        for (int o = o0; o < o1; ++o) row[o] += bias.value[o];
        if (relu_) ReLU::forward(row + o0, row + o0, o1 - o0);
      }
    }
  }
}

template <class T>
void Linear<T>::backward(const T* x, const T* y, const T* dy, T* dx, int batch) {
  const size_t n = static_cast<size_t>(batch) * out_;
  grad_.resize(n);
  if (relu_) ReLU::mask(y, dy, grad_.data(), n);
  else std::copy(dy, dy + n, grad_.begin());
  const T *g = grad_.data(), *w = weight.value.data();
  T* dw = weight.grad.data();
  const int workers = workers_for(static_cast<double>(batch) * in_ * out_);
#pragma omp parallel num_threads(workers) if (workers > 1)
  {
    const int t = omp_get_thread_num(), team = omp_get_num_threads();
    const auto [o0, o1] = partition(out_, team, t);  // rows of dW: dW += g^T x
    if (o1 > o0) {
      gemm(true, false, o1 - o0, in_, batch, g + o0, out_, x, in_, dw + static_cast<size_t>(o0) * in_, in_, true);
      for (int b = 0; b < batch; ++b)
        for (int o = o0; o < o1; ++o) bias.grad[o] += grad_[static_cast<size_t>(b) * out_ + o];
    }
    const auto [i0, i1] = partition(in_, team, t);  // columns of dx: dx += g W
    if (dx && i1 > i0) gemm(false, false, batch, i1 - i0, out_, g, out_, w + i0, in_, dx + i0, in_, true);
  }
}

template class Linear<float>;
template class Linear<double>;

}  // namespace raygate::train::nn
