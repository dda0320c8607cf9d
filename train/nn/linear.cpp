#include "train/nn/linear.hpp"

#include <algorithm>
#include <stdexcept>

#include <Eigen/Core>

#include "train/nn/relu.hpp"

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

template <class T>
void Linear<T>::forward(const T* x, T* y, int batch) const {
  RowMap<T> ym(y, batch, out_);
  ym.noalias() = ConstRowMap<T>(x, batch, in_) * ConstRowMap<T>(weight.value.data(), out_, in_).transpose();
  for (int b = 0; b < batch; ++b) {
    T* row = y + static_cast<size_t>(b) * out_;
    for (int o = 0; o < out_; ++o) row[o] += bias.value[o];
    if (relu_) ReLU::forward(row, row, out_);
  }
}

template <class T>
void Linear<T>::backward(const T* x, const T* y, const T* dy, T* dx, int batch) {
  const size_t n = static_cast<size_t>(batch) * out_;
  grad_.resize(n);
  if (relu_) ReLU::mask(y, dy, grad_.data(), n);
  else std::copy(dy, dy + n, grad_.begin());
  ConstRowMap<T> g(grad_.data(), batch, out_);
  RowMap<T>(weight.grad.data(), out_, in_).noalias() += g.transpose() * ConstRowMap<T>(x, batch, in_);
  for (int b = 0; b < batch; ++b)
    for (int o = 0; o < out_; ++o) bias.grad[o] += grad_[static_cast<size_t>(b) * out_ + o];
  if (dx) RowMap<T>(dx, batch, in_).noalias() += g * ConstRowMap<T>(weight.value.data(), out_, in_);
}

template class Linear<float>;
template class Linear<double>;

}  // namespace raygate::train::nn
