#include "train/nn/allocator.hpp"

#include <malloc.h>

namespace raygate::train::nn {

void keep_freed_memory() {
  // Blocks under 64 MB come from the heap, and a heap keeps up to 256 MB free at its top.
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
}

}  // namespace raygate::train::nn
