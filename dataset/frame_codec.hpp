#pragma once
// One frame <-> the bytes of its chunk in /frames. Frames are compressed by us, in the
// caller's threads, and written with HDF5's direct chunk write: the bytes are a standard
// zlib stream, so HDF5's deflate filter (and h5py) reads them like any gzip dataset.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "dataset/raster_deflate.hpp"

namespace raygate::dataset {

struct CompressedFrame {
  std::vector<uint8_t> bytes;  // zlib stream, or the frame itself when `raw`
  bool raw = false;            // stored with the deflate filter skipped (chunk filter mask 1)
  uint32_t crc32 = 0;          // CRC-32 (zlib's) of `bytes`: what /checksums/frames holds
};

// How compress_frame codes a frame: raster_deflate's fixed codes (fastest), its dynamic
// codes (about a fifth fewer bytes for about 1.5x the time), or Auto: fixed, and dynamic
// instead when fixed leaves more than a fifth of the raw bytes (busy frames).
enum class FrameCoding { Fixed, Dynamic, Auto };

// Compresses one RGB frame (height x width x 3 bytes, row-major HWC). Deterministic and
// thread-safe: call it from the threads that render.
CompressedFrame compress_frame(const uint8_t* rgb, int height, int width, FrameCoding coding = FrameCoding::Auto);

// Decodes a chunk into `rgb` (frame_bytes bytes). False when the stream is corrupt or does
// not hold exactly frame_bytes bytes (zlib's Adler-32 is checked). Thread-safe.
bool decompress_frame(const uint8_t* data, size_t size, bool raw, uint8_t* rgb, size_t frame_bytes);

uint32_t crc32(const uint8_t* data, size_t size);

}  // namespace raygate::dataset
