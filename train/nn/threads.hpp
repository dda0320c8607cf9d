#pragma once
// Thread count for the network: the layers' OpenMP loops (over batch items, or over output
// blocks of one product) use it; Eigen's GEMMs run single-threaded inside them.
// Results are deterministic for a fixed count (static partitions, reductions in thread order).
#include <utility>

namespace raygate::train::nn {

// Sets the threads used by every layer (>= 1).
void set_threads(int threads);
int threads();
// A --threads value as a count: `requested` when positive, else every core (at least 1).
int threads_for(int requested);

// Items [begin, end) of `count` that worker `index` of `workers` handles: contiguous, fixed.
inline std::pair<int, int> partition(int count, int workers, int index) {
  const int base = count / workers, extra = count % workers;
  const int begin = index * base + (index < extra ? index : extra);
  return {begin, begin + base + (index < extra ? 1 : 0)};
}

}  // namespace raygate::train::nn
