#include "train/nn/linear.hpp"

#include <algorithm>
#include <stdexcept>

#include <Eigen/Core>

#include <omp.h>

#include "train/nn/relu.hpp"
#include "train/nn/threads.hpp"

namespace raygate::train::nn {

template <class T>
using RowMap = Eigen::Map<Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;
template <class T>
using ConstRowMap = Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;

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
  ConstRowMap<T> xm(x, batch, in_), wm(weight.value.data(), out_, in_);
  RowMap<T> ym(y, batch, out_);
  const int workers = workers_for(static_cast<double>(batch) * in_ * out_);
#pragma omp parallel num_threads(workers) if (workers > 1)
  {
    const auto [o0, o1] = partition(out_, workers, omp_get_thread_num());
    if (o1 > o0) {
      ym.middleCols(o0, o1 - o0).noalias() = xm * wm.middleRows(o0, o1 - o0).transpose();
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
  ConstRowMap<T> g(grad_.data(), batch, out_), xm(x, batch, in_), wm(weight.value.data(), out_, in_);
  RowMap<T> dw(weight.grad.data(), out_, in_);
  const int workers = workers_for(static_cast<double>(batch) * in_ * out_);
#pragma omp parallel num_threads(workers) if (workers > 1)
  {
    const int t = omp_get_thread_num();
    const auto [o0, o1] = partition(out_, workers, t);  // rows of dW
    if (o1 > o0) {
      dw.middleRows(o0, o1 - o0).noalias() += g.middleCols(o0, o1 - o0).transpose() * xm;
      for (int b = 0; b < batch; ++b)
        for (int o = o0; o < o1; ++o) bias.grad[o] += grad_[static_cast<size_t>(b) * out_ + o];
    }
    const auto [i0, i1] = partition(in_, workers, t);  // columns of dx
    if (dx && i1 > i0) RowMap<T>(dx, batch, in_).middleCols(i0, i1 - i0).noalias() += g * wm.middleCols(i0, i1 - i0);
  }
}

template class Linear<float>;
template class Linear<double>;

}  // namespace raygate::train::nn
