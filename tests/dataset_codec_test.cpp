// The frame codec: raster_deflate streams decode exactly with libdeflate and with HDF5's
// own deflate filter (zlib), on images and on adversarial inputs; the SIMD and portable
// match finders give identical bytes; corrupt streams are refused.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <libdeflate.h>

#include <algorithm>
#include <random>

#include "dataset/frame_codec.hpp"
#include "dataset/raster_deflate.hpp"
#include "dataset/synthetic_frames.hpp"

namespace raygate::dataset {
namespace {

std::vector<uint8_t> encode(const std::vector<uint8_t>& in, size_t px, size_t row,
                            RasterCoding coding = RasterCoding::Dynamic, bool simd = true) {
  std::vector<uint8_t> out(raster_deflate_bound(in.size()));
  out.resize(raster_deflate(in.data(), in.size(), px, row, out.data(), out.size(), coding, simd));
  return out;
}

constexpr RasterCoding kCodings[] = {RasterCoding::Fixed, RasterCoding::Dynamic};

bool libdeflate_decodes(const std::vector<uint8_t>& stream, const std::vector<uint8_t>& want) {
  std::vector<uint8_t> got(want.size());
  libdeflate_decompressor* d = libdeflate_alloc_decompressor();
  const auto r = libdeflate_zlib_decompress(d, stream.data(), stream.size(), got.data(), got.size(), nullptr);
  libdeflate_free_decompressor(d);
  return r == LIBDEFLATE_SUCCESS && got == want;
}

// Writes the stream as the one chunk of an in-memory HDF5 dataset with the deflate filter
// and reads it back through HDF5 (zlib's inflate), as h5py would.
std::vector<uint8_t> hdf5_decode(const std::vector<uint8_t>& stream, size_t n) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_fapl_core(fapl, 1 << 20, false);
  const hid_t f = H5Fcreate("codec-test-in-memory.h5", H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  const hsize_t dims[1] = {n};
  const hid_t space = H5Screate_simple(1, dims, nullptr);
  const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  H5Pset_chunk(dcpl, 1, dims);
  H5Pset_deflate(dcpl, 1);
  const hid_t d = H5Dcreate2(f, "x", H5T_STD_U8LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  const hsize_t offset[1] = {0};
  std::vector<uint8_t> got(n, 0xAA);
  if (H5Dwrite_chunk(d, H5P_DEFAULT, 0, offset, stream.size(), stream.data()) < 0 ||
      H5Dread(d, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, got.data()) < 0)
    got.clear();
  H5Dclose(d);
  H5Pclose(dcpl);
  H5Sclose(space);
  H5Fclose(f);
  H5Pclose(fapl);
  return got;
}

// Inputs that stress the parser and the Huffman builder: noise over small alphabets,
// runs, repeats at the candidate distances and elsewhere, skewed (Fibonacci) frequencies.
std::vector<uint8_t> make_input(std::mt19937& rng, int kind, size_t n, size_t row) {
  std::vector<uint8_t> v(n);
  const unsigned alphabet = 1 + rng() % 256;
  for (size_t i = 0; i < n; ++i) {
    switch (kind) {
      case 0: v[i] = uint8_t(rng() % alphabet); break;
      case 1: v[i] = uint8_t((i / (1 + rng() % 7)) % alphabet); break;
      case 2: v[i] = rng() % 10 ? (i ? v[i - 1] : 0) : uint8_t(rng()); break;
      case 3: v[i] = i >= row && rng() % 3 ? v[i - row] : uint8_t(rng() % alphabet); break;
      case 4: v[i] = i >= 3 && rng() % 4 ? v[i - 3] : uint8_t(rng()); break;
      default: {  // symbol s appears about fib(s) times: forces deep trees to be limited
        static const std::vector<uint8_t> skewed = [] {
          std::vector<uint8_t> s;
          uint64_t a = 1, b = 1;
          for (int sym = 0; sym < 24; ++sym) {
            for (uint64_t k = 0; k < a && s.size() < 200000; ++k) s.push_back(uint8_t(sym * 7));
            const uint64_t c = a + b;
            a = b;
            b = c;
          }
          return s;
        }();
        v[i] = skewed[rng() % skewed.size()];
      }
    }
  }
  return v;
}

TEST(RasterDeflate, DecodesExactlyWithLibdeflateAndHdf5OnAdversarialInputs) {
  std::mt19937 rng(3);
  int compressed = 0;
  for (int t = 0; t < 1500; ++t) {
    const size_t n = 1 + rng() % (t < 1400 ? 3000 : 120000), px = 1 + rng() % 4, row = px * (1 + rng() % 80);
    const auto in = make_input(rng, t % 6, n, row);
    for (const RasterCoding coding : kCodings) {
      const auto stream = encode(in, px, row, coding);
      if (stream.empty()) continue;  // not smaller than the input: stored raw instead
      ++compressed;
      EXPECT_LT(stream.size(), in.size());
      ASSERT_TRUE(libdeflate_decodes(stream, in)) << "case " << t << ", " << n << " bytes, kind " << t % 6;
      if (t % 10 == 0) {
        ASSERT_EQ(hdf5_decode(stream, in.size()), in) << "case " << t;
      }
      ASSERT_EQ(encode(in, px, row, coding, false), stream) << "SIMD and portable paths differ, case " << t;
    }
  }
  EXPECT_GT(compressed, 1700);
}

TEST(RasterDeflate, SkewedFrequenciesGetLengthLimitedCodes) {
  // Symbol s occurs fib(s) times: an optimal Huffman code would need codes of 23 bits,
  // more than deflate's 15.
  std::vector<uint8_t> in;
  uint64_t a = 1, b = 1;
  for (int sym = 0; sym < 24; ++sym) {
    in.insert(in.end(), a, uint8_t(sym * 11 + 1));
    const uint64_t c = a + b;
    a = b;
    b = c;
  }
  std::shuffle(in.begin(), in.end(), std::mt19937(8));
  const auto stream = encode(in, 3, 900, RasterCoding::Dynamic);
  ASSERT_FALSE(stream.empty());
  EXPECT_TRUE(libdeflate_decodes(stream, in));
  EXPECT_EQ(hdf5_decode(stream, in.size()), in);
}

TEST(RasterDeflate, FramesRoundTripAndPathsAgree) {
  for (const auto& [h, w] : {std::pair{168, 300}, {42, 75}, {7, 5}, {1, 1000}, {300, 2}}) {
    std::vector<uint8_t> frame(size_t(h) * w * 3);
    synthetic_frame(frame.data(), h, w, 17);
    for (const RasterCoding coding : kCodings) {
      const auto stream = encode(frame, 3, size_t(w) * 3, coding);
      ASSERT_FALSE(stream.empty()) << w << "x" << h;
      EXPECT_TRUE(libdeflate_decodes(stream, frame)) << w << "x" << h;
      EXPECT_EQ(hdf5_decode(stream, frame.size()), frame) << w << "x" << h;
      EXPECT_EQ(encode(frame, 3, size_t(w) * 3, coding, false), stream);
    }
  }
  // Dynamic codes fit the frame: smaller than the fixed ones.
  std::vector<uint8_t> frame(168 * 300 * 3);
  synthetic_frame(frame.data(), 168, 300, 3);
  EXPECT_LT(encode(frame, 3, 900, RasterCoding::Dynamic).size(), encode(frame, 3, 900, RasterCoding::Fixed).size());
}

TEST(RasterDeflate, FlatAndNoiseInputs) {
  const std::vector<uint8_t> zeros(151200, 0);
  std::mt19937 rng(4);
  std::vector<uint8_t> noise(151200);
  for (auto& b : noise) b = uint8_t(rng());
  for (const RasterCoding coding : kCodings) {
    const auto z = encode(zeros, 3, 900, coding);
    ASSERT_FALSE(z.empty());
    EXPECT_LT(z.size(), 1000u);
    EXPECT_TRUE(libdeflate_decodes(z, zeros));
    EXPECT_TRUE(encode(noise, 3, 900, coding).empty());  // no gain: the caller stores it raw
    EXPECT_TRUE(encode(std::vector<uint8_t>(10, 1), 3, 9, coding).empty());  // too small to bother
  }
  // Far 3-byte matches cost more than their bytes with fixed codes: the encoder must stop
  // in time rather than overrun its buffer.
  std::vector<uint8_t> stripes(30000 * 3);
  for (size_t i = 0; i < stripes.size(); ++i) stripes[i] = uint8_t(i < 30000 ? rng() : stripes[i - 30000]);
  for (size_t i = 30000; i < stripes.size(); i += 4) stripes[i] ^= 0x55;  // breaks every match after 3 bytes
  for (const RasterCoding coding : kCodings) {
    const auto s = encode(stripes, 1, 30000, coding);
    if (!s.empty()) {
      EXPECT_TRUE(libdeflate_decodes(s, stripes));
    }
  }
}

TEST(FrameCodec, CompressedFramesDecodeAndCorruptionIsRefused) {
  const int h = 84, w = 150;
  std::vector<uint8_t> frame(size_t(h) * w * 3), back(frame.size());
  synthetic_frame(frame.data(), h, w, 5);
  const CompressedFrame c = compress_frame(frame.data(), h, w);
  EXPECT_FALSE(c.raw);
  EXPECT_EQ(c.crc32, crc32(c.bytes.data(), c.bytes.size()));
  ASSERT_TRUE(decompress_frame(c.bytes.data(), c.bytes.size(), false, back.data(), back.size()));
  EXPECT_EQ(back, frame);
  EXPECT_FALSE(decompress_frame(c.bytes.data(), c.bytes.size(), false, back.data(), back.size() - 1));
  EXPECT_FALSE(decompress_frame(c.bytes.data(), c.bytes.size() / 2, false, back.data(), back.size()));
  std::mt19937 rng(6);
  int refused = 0;
  for (int t = 0; t < 200; ++t) {
    auto bad = c.bytes;
    bad[rng() % bad.size()] ^= uint8_t(1u << (rng() % 8));
    refused += !decompress_frame(bad.data(), bad.size(), false, back.data(), back.size());
  }
  EXPECT_EQ(refused, 200);  // zlib's Adler-32 catches what the format does not
  EXPECT_EQ(crc32(reinterpret_cast<const uint8_t*>("123456789"), 9), 0xCBF43926u);  // zlib's CRC-32
}

}  // namespace
}  // namespace raygate::dataset
