#pragma once
// A named parameter tensor: the value and its gradient, named and shaped as the equivalent
// PyTorch module's state_dict entry (e.g. "conv1.weight" [128,3,8,8]), row-major.
#include <cstddef>
#include <string>
#include <vector>

namespace raygate::train::nn {

template <class T>
struct Parameter {
  std::string name;
  std::vector<int> shape;
  std::vector<T> value;  // row-major over shape
  std::vector<T> grad;   // same size; backward passes add to it

  Parameter() = default;
  Parameter(std::string n, std::vector<int> s) : name(std::move(n)), shape(std::move(s)) {
    size_t count = 1;
    for (int d : shape) count *= static_cast<size_t>(d);
    value.assign(count, T(0));
    grad.assign(count, T(0));
  }
  size_t size() const { return value.size(); }
  T* data() { return value.data(); }
  const T* data() const { return value.data(); }
  T* gradient() { return grad.data(); }
  const T* gradient() const { return grad.data(); }
  void zero_grad() { std::fill(grad.begin(), grad.end(), T(0)); }
};

}  // namespace raygate::train::nn
