#pragma once
// A fast deflate encoder for raster images. It looks for LZ77 matches only where images
// repeat themselves: at the distance of the pixel to the left and of the pixel above
// (found with SIMD byte compares, no hash tables), then codes everything as one
// dynamic-Huffman block. The output is a standard zlib stream (RFC 1950/1951), so HDF5's
// deflate filter, h5py, zlib and libdeflate all read it. On raycaster frames it is several
// times faster than libdeflate level 1 for a slightly larger output (docs/dataset.md).
#include <cstddef>
#include <cstdint>

namespace raygate::dataset {

// The most bytes raster_deflate can write for n input bytes.
size_t raster_deflate_bound(size_t n);

// Compresses `n` bytes of an image with rows of `row_bytes` bytes and pixels of
// `pixel_bytes` bytes into `out` (capacity >= raster_deflate_bound(n)) as a zlib stream.
// Returns the stream's size, or 0 when it would not be smaller than the input (store it
// raw then). Deterministic: the same input gives the same bytes on every build and
// thread count. Thread-safe (scratch space is per thread).
size_t raster_deflate(const uint8_t* in, size_t n, size_t pixel_bytes, size_t row_bytes,
                      uint8_t* out, size_t capacity);
// The same without the SIMD match finder, for tests: the bytes must be identical.
size_t raster_deflate_portable(const uint8_t* in, size_t n, size_t pixel_bytes, size_t row_bytes,
                               uint8_t* out, size_t capacity);

}  // namespace raygate::dataset
