#pragma once
// A fast deflate encoder for raster images. It looks for LZ77 matches only where images
// repeat themselves: at the distance of the pixel to the left and of the pixel above
// (found with SIMD byte compares, no hash tables), then codes everything as one Huffman
// block (fixed or dynamic codes). The output is a standard zlib stream (RFC 1950/1951), so
// HDF5's deflate filter, h5py, zlib and libdeflate all read it. On raycaster frames it is
// several times faster than libdeflate level 1 (figures in docs/dataset.md).
#include <cstddef>
#include <cstdint>

namespace raygate::dataset {

// How the parse is coded: with deflate's fixed Huffman codes, in one pass (the fastest),
// or with codes made for each input (dynamic: a second pass; smaller output).
enum class RasterCoding { Fixed, Dynamic };

// The most bytes raster_deflate can write for n input bytes.
size_t raster_deflate_bound(size_t n);

// Compresses `n` bytes of an image with rows of `row_bytes` bytes and pixels of
// `pixel_bytes` bytes into `out` (capacity >= raster_deflate_bound(n)) as a zlib stream.
// Returns the stream's size, or 0 when it would not be smaller than the input (store it
// raw then). Deterministic: the same input and coding give the same bytes on every build
// and thread count; `simd` false takes the portable match finder (for tests: same bytes).
// Thread-safe (scratch space is per thread).
size_t raster_deflate(const uint8_t* in, size_t n, size_t pixel_bytes, size_t row_bytes, uint8_t* out,
                      size_t capacity, RasterCoding coding = RasterCoding::Dynamic, bool simd = true);

}  // namespace raygate::dataset
