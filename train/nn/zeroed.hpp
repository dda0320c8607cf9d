#pragma once
// v resized to n and cleared: the activation gradients the backward passes add into.
#include <algorithm>
#include <cstddef>
#include <cstring>
#include <vector>

namespace raygate::train::nn {

template <class T>
void zeroed(std::vector<T>& v, size_t n) {
  v.resize(n);
  T* p = v.data();
  // Large buffers: cleared in parallel (the conv1 output gradient is ~50 MB at batch 32).
#pragma omp parallel for schedule(static) if (n > (1u << 20))
  for (long i = 0; i < static_cast<long>(n); i += 4096) std::memset(p + i, 0, sizeof(T) * std::min<size_t>(4096, n - i));
}

}  // namespace raygate::train::nn
