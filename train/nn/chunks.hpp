#pragma once
// Elementwise work over many parameter tensors at once: each tensor is cut into chunks and all
// chunks are shared out in one parallel loop (one fork and join, balanced however unequal the
// tensors are). Elementwise, so any split gives the same numbers.
#include <algorithm>
#include <utility>
#include <vector>

#include "train/nn/parameter.hpp"

namespace raygate::train::nn {

// Calls fn(i, start, length) for chunks of parameters[i], from all threads.
template <class T, class Fn>
void for_each_chunk(const std::vector<Parameter<T>*>& parameters, Fn fn) {
  constexpr long kChunk = 1 << 14;
  std::vector<std::pair<size_t, long>> work;  // (tensor, first element)
  for (size_t i = 0; i < parameters.size(); ++i)
    for (long start = 0; start < static_cast<long>(parameters[i]->size()); start += kChunk) work.emplace_back(i, start);
#pragma omp parallel for schedule(static)
  for (long w = 0; w < static_cast<long>(work.size()); ++w) {
    const auto [i, start] = work[w];
    fn(i, start, std::min(kChunk, static_cast<long>(parameters[i]->size()) - start));
  }
}

}  // namespace raygate::train::nn
