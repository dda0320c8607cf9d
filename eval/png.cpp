#include "eval/png.hpp"

#include <libdeflate.h>

#include <algorithm>
#include <cstdint>
#include <memory>
#include <stdexcept>

namespace raygate::eval {
namespace {

void put_u32(std::string& out, uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out.push_back(static_cast<char>((v >> shift) & 0xff));
}

// A chunk: length, type, data, and the CRC-32 of type and data (PNG spec, section 5.3).
void put_chunk(std::string& out, const char type[4], const std::string& data) {
  put_u32(out, static_cast<uint32_t>(data.size()));
  const size_t start = out.size();
  out.append(type, 4);
  out += data;
  put_u32(out, libdeflate_crc32(0, out.data() + start, out.size() - start));
}

}  // namespace

std::string encode_png(const cv::Mat& image) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw std::invalid_argument("PNG: the image must be 8-bit grey or BGR and not empty");
  const int channels = image.channels(), width = image.cols, height = image.rows;

  // Scanlines, each after its filter byte; filter 0 (none): plots and frames compress well
  // enough, and the writer stays simple.
  const size_t row_bytes = static_cast<size_t>(width) * channels;
  std::string raw(static_cast<size_t>(height) * (row_bytes + 1), '\0');
  for (int y = 0; y < height; ++y) {
    const uint8_t* src = image.ptr<uint8_t>(y);
    char* dst = &raw[static_cast<size_t>(y) * (row_bytes + 1) + 1];
    if (channels == 1) {
      std::copy(src, src + row_bytes, dst);
    } else {
      for (int x = 0; x < width; ++x) {  // BGR -> RGB
        dst[3 * x] = static_cast<char>(src[3 * x + 2]);
        dst[3 * x + 1] = static_cast<char>(src[3 * x + 1]);
        dst[3 * x + 2] = static_cast<char>(src[3 * x]);
      }
    }
  }

  std::unique_ptr<libdeflate_compressor, decltype(&libdeflate_free_compressor)> compressor(
      libdeflate_alloc_compressor(6), libdeflate_free_compressor);
  if (!compressor) throw std::bad_alloc();
  std::string zlib(libdeflate_zlib_compress_bound(compressor.get(), raw.size()), '\0');
  zlib.resize(libdeflate_zlib_compress(compressor.get(), raw.data(), raw.size(), zlib.data(), zlib.size()));
  if (zlib.empty()) throw std::runtime_error("PNG: compression failed");

  std::string header;
  put_u32(header, static_cast<uint32_t>(width));
  put_u32(header, static_cast<uint32_t>(height));
  header += '\x08';                            // bit depth
  header += channels == 1 ? '\x00' : '\x02';   // colour type: grey or RGB
  header += std::string(3, '\0');              // deflate, adaptive filtering, no interlace
  std::string out("\x89PNG\r\n\x1a\n", 8);
  put_chunk(out, "IHDR", header);
  put_chunk(out, "IDAT", zlib);
  put_chunk(out, "IEND", "");
  return out;
}

}  // namespace raygate::eval
