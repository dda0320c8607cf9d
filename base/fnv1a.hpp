#pragma once
// FNV-1a, 64 bits: the checksum of a checkpoint's tensors and the digests ranks compare to
// find one that differs from rank 0. Not for security: it detects accidents.
#include <cstddef>
#include <cstdint>

namespace raygate {

inline constexpr uint64_t kFnv1aBasis = 0xcbf29ce484222325ull;

// Continues hash `h` over `bytes` bytes at `data` (from kFnv1aBasis for a new hash).
inline uint64_t fnv1a(const void* data, size_t bytes, uint64_t h = kFnv1aBasis) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  return h;
}

}  // namespace raygate
