#pragma once
// The tensor files the PyTorch reference scripts read and write (bench/tensor_file.py):
// records of u32 name length, name, u32 ndim, ndim x u32 dims, float32 data (C order).
#include <cstdint>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace raygate::train {

struct Tensor {
  std::vector<uint32_t> dims;
  std::vector<float> data;
};
using Tensors = std::map<std::string, Tensor>;

inline void write_tensor(std::ofstream& f, const std::string& name, const std::vector<uint32_t>& dims, const float* data) {
  const uint32_t n = static_cast<uint32_t>(name.size()), nd = static_cast<uint32_t>(dims.size());
  size_t count = 1;
  for (uint32_t d : dims) count *= d;
  f.write(reinterpret_cast<const char*>(&n), 4).write(name.data(), n).write(reinterpret_cast<const char*>(&nd), 4);
  f.write(reinterpret_cast<const char*>(dims.data()), 4 * nd).write(reinterpret_cast<const char*>(data), 4 * count);
}

// Every parameter of `model` (anything with parameters() of nn::Parameter), named and shaped as
// its state_dict entry.
template <class Net>
void write_parameters(std::ofstream& f, const Net& model) {
  for (const auto* p : model.parameters()) {
    std::vector<uint32_t> dims(p->shape.begin(), p->shape.end());
    write_tensor(f, p->name, dims, p->data());
  }
}

inline Tensors read_tensors(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  Tensors out;
  uint32_t n;
  while (f.read(reinterpret_cast<char*>(&n), 4)) {
    std::string name(n, '\0');
    uint32_t nd;
    f.read(name.data(), n).read(reinterpret_cast<char*>(&nd), 4);
    Tensor t;
    t.dims.resize(nd);
    f.read(reinterpret_cast<char*>(t.dims.data()), 4 * nd);
    size_t count = 1;
    for (uint32_t d : t.dims) count *= d;
    t.data.resize(count);
    f.read(reinterpret_cast<char*>(t.data.data()), 4 * count);
    out[name] = std::move(t);
  }
  return out;
}

}  // namespace raygate::train
