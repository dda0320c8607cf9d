#pragma once
// Sigmoid: y = 1 / (1 + exp(-x)), elementwise over n values (the GA attention gate).
#include <cmath>
#include <cstddef>

namespace raygate::train::nn {

struct Sigmoid {
  template <class T>
  static void forward(const T* x, T* y, size_t n) {
    using std::exp;
    for (size_t i = 0; i < n; ++i) y[i] = T(1) / (T(1) + exp(-x[i]));
  }
  // dx [n] += dy * y * (1 - y), from the saved output y.
  template <class T>
  static void backward(const T* y, const T* dy, T* dx, size_t n) {
    for (size_t i = 0; i < n; ++i) dx[i] += dy[i] * y[i] * (T(1) - y[i]);
  }
};

}  // namespace raygate::train::nn
