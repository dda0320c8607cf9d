#include "dataset/frame_codec.hpp"

#include <libdeflate.h>

#include <cstring>
#include <memory>

#include "dataset/raster_deflate.hpp"

namespace raygate::dataset {
namespace {

struct FreeDecompressor {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

libdeflate_decompressor* thread_decompressor() {
  thread_local std::unique_ptr<libdeflate_decompressor, FreeDecompressor> d(libdeflate_alloc_decompressor());
  return d.get();
}

}  // namespace

CompressedFrame compress_frame(const uint8_t* rgb, int height, int width, FrameCoding coding) {
  const size_t row = size_t(width) * 3, n = row * size_t(height);
  thread_local std::vector<uint8_t> scratch;
  if (scratch.size() < raster_deflate_bound(n)) scratch.resize(raster_deflate_bound(n));
  CompressedFrame f;
  size_t size = 0;
  if (coding != FrameCoding::Dynamic) size = raster_deflate(rgb, n, 3, row, scratch.data(), scratch.size(), RasterCoding::Fixed);
  if (coding == FrameCoding::Dynamic || (coding == FrameCoding::Auto && (size == 0 || size > n / 5)))
    size = raster_deflate(rgb, n, 3, row, scratch.data(), scratch.size(), RasterCoding::Dynamic);
  if (size) {
    f.bytes.assign(scratch.data(), scratch.data() + size);
  } else {  // incompressible (noise): the chunk holds the frame as is
    f.raw = true;
    f.bytes.assign(rgb, rgb + n);
  }
  f.crc32 = crc32(f.bytes.data(), f.bytes.size());
  return f;
}

bool decompress_frame(const uint8_t* data, size_t size, bool raw, uint8_t* rgb, size_t frame_bytes) {
  if (raw) {
    if (size != frame_bytes) return false;
    std::memcpy(rgb, data, size);
    return true;
  }
  // A null actual-size pointer makes libdeflate demand exactly frame_bytes of output.
  return libdeflate_zlib_decompress(thread_decompressor(), data, size, rgb, frame_bytes, nullptr) ==
         LIBDEFLATE_SUCCESS;
}

uint32_t crc32(const uint8_t* data, size_t size) { return libdeflate_crc32(0, data, size); }

}  // namespace raygate::dataset
