#pragma once
// Softmax over each row: x [rows, cols] -> y [rows, cols], y = exp(x - max) / sum (stable).
#include <cmath>
#include <cstddef>

namespace raygate::train::nn {

struct Softmax {
  template <class T>
  static void forward(const T* x, T* y, int rows, int cols) {
    using std::exp;
    for (int r = 0; r < rows; ++r) {
      const T* xr = x + static_cast<size_t>(r) * cols;
      T* yr = y + static_cast<size_t>(r) * cols;
      T top = xr[0];
      for (int c = 1; c < cols; ++c) top = xr[c] > top ? xr[c] : top;
      T sum(0);
      for (int c = 0; c < cols; ++c) sum += (yr[c] = exp(xr[c] - top));
      for (int c = 0; c < cols; ++c) yr[c] /= sum;
    }
  }
  // dx [rows, cols] += y * (dy - <dy, y>) per row, from the saved output y.
  template <class T>
  static void backward(const T* y, const T* dy, T* dx, int rows, int cols) {
    for (int r = 0; r < rows; ++r) {
      const size_t o = static_cast<size_t>(r) * cols;
      T dot(0);
      for (int c = 0; c < cols; ++c) dot += dy[o + c] * y[o + c];
      for (int c = 0; c < cols; ++c) dx[o + c] += y[o + c] * (dy[o + c] - dot);
    }
  }
};

}  // namespace raygate::train::nn
