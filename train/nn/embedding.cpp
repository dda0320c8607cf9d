#include "train/nn/embedding.hpp"

#include <algorithm>
#include <stdexcept>

namespace raygate::train::nn {

template <class T>
Embedding<T>::Embedding(const std::string& name, int vocabulary, int dim)
    : weight(name + ".weight", {vocabulary, dim}), vocabulary_(vocabulary), dim_(dim) {
  if (vocabulary < 1 || dim < 1) throw std::runtime_error(name + ": sizes must be positive");
}

template <class T>
void Embedding<T>::forward(const int* tokens, int n, T* y) const {
  for (int i = 0; i < n; ++i) {
    const int t = tokens[i];
    if (t < 0 || t >= vocabulary_)
      throw std::runtime_error("token id " + std::to_string(t) + " is outside the vocabulary of " +
                               std::to_string(vocabulary_) + " words");
    std::copy(weight.value.begin() + static_cast<size_t>(t) * dim_, weight.value.begin() + static_cast<size_t>(t + 1) * dim_,
              y + static_cast<size_t>(i) * dim_);
  }
}

template <class T>
void Embedding<T>::backward(const int* tokens, int n, const T* dy) {
  for (int i = 0; i < n; ++i) {
    T* row = weight.grad.data() + static_cast<size_t>(tokens[i]) * dim_;
    for (int d = 0; d < dim_; ++d) row[d] += dy[static_cast<size_t>(i) * dim_ + d];
  }
}

template class Embedding<float>;
template class Embedding<double>;

}  // namespace raygate::train::nn
