#pragma once
// Eigen's GEMMs allocate their packing buffers (hundreds of KB) on every call. With glibc's
// defaults such blocks go back to the OS when freed (above the mmap threshold, or by trimming
// a thread's arena), so every product faults its pages in again: a measured 2x on conv1's
// backward. Call once at start-up to keep freed memory in the process instead.
namespace raygate::train::nn {

void keep_freed_memory();

}  // namespace raygate::train::nn
