#pragma once
// Embedding (PyTorch's nn.Embedding): token ids [n] -> rows of W [V, D] ("name.weight"),
// y [n, D]. A token outside [0, V) is an error, never a silent index.
#include <string>

#include "train/nn/parameter.hpp"

namespace raygate::train::nn {

template <class T>
class Embedding {
 public:
  Embedding(const std::string& name, int vocabulary, int dim);

  int vocabulary() const { return vocabulary_; }
  int dim() const { return dim_; }
  Parameter<T> weight;  // [V, D]

  // tokens [n] -> y [n, D] (overwritten); throws for an id outside the vocabulary.
  void forward(const int* tokens, int n, T* y) const;
  // weight.grad[token] += dy row, for each of the n tokens.
  void backward(const int* tokens, int n, const T* dy);

 private:
  int vocabulary_, dim_;
};

}  // namespace raygate::train::nn
