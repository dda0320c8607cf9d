// The raycaster. A frame is drawn row by row into a small 32-bit row buffer that stays in
// L1, then packed to RGB:
//   1. per frame, per column: the ray, its wall hit (the room is a box: two divisions),
//      the wall's first/last row, texture step and five shaded palette colours;
//   2. per row: the floor or ceiling plane's world coordinates along the row are linear in
//      the column, so fixed-point start + step (exact integer adds); a 16-entry palette per
//      row, computed at construction, holds the row's light;
//   3. per pixel: bit masks pick the texel (power-of-two bricks and tiles), one compare picks
//      wall or flat; then the sprites, far to near, copy from pre-rasterised bitmaps where
//      they are nearer than the column's wall.
// The AVX-512 kernels, the AVX2 ones and the plain C++ ones compute the same integers, byte
// for byte.
#include "generator/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

#if defined(__AVX512F__) && defined(__AVX512BW__)
// GCC 12 warns inside its own AVX-512 headers (their "undefined" registers).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#define RAYGATE_RENDER_AVX512 1
#elif defined(__AVX2__)
#include <immintrin.h>
#define RAYGATE_RENDER_AVX2 1
#endif

#include "generator/sprites.hpp"
#include "generator/textures.hpp"

namespace raygate {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kLanes = 16;
constexpr int kFlatFrac = 12;       // floor/ceiling world coordinates: 20.12 fixed point
constexpr int kWallFrac = 16;       // wall texture height: 16.16 fixed point
constexpr double kNear = 1.0;       // sprites nearer than this are not drawn
constexpr double kTexelsPerUnit = 4;

int padded(int w) { return (w + kLanes - 1) / kLanes * kLanes; }

// A 64-byte aligned array (vector loads never split a cache line).
template <class T>
class Aligned {
 public:
  Aligned() = default;
  Aligned(const Aligned&) = delete;
  Aligned& operator=(const Aligned&) = delete;
  void resize(size_t n) {
    std::free(data_);
    data_ = static_cast<T*>(std::aligned_alloc(64, (n * sizeof(T) + 63) / 64 * 64));
    std::memset(static_cast<void*>(data_), 0, n * sizeof(T));
  }
  ~Aligned() { std::free(data_); }
  T* get() const { return data_; }
  T& operator[](size_t i) const { return data_[i]; }

 private:
  T* data_ = nullptr;
};

// One frame's per-column data and row buffer, reused by each thread (render is const).
struct Scratch {
  int capacity = 0;
  Aligned<int32_t> top, bottom, v0, dv, mortar_threshold;
  Aligned<uint32_t> course[4], mortar;
  Aligned<double> depth;
  Aligned<uint32_t> row;
  Aligned<int32_t> colmap[kObjectsPerEpisode];
  Aligned<uint16_t> visible[kObjectsPerEpisode];

  void reserve(int wp) {
    if (capacity >= wp) return;
    for (auto* a : {&top, &bottom, &v0, &dv, &mortar_threshold}) a->resize(wp);
    for (auto& c : course) c.resize(wp);
    mortar.resize(wp);
    depth.resize(wp);
    row.resize(wp);
    for (auto& c : colmap) c.resize(wp + kLanes);
    for (auto& v : visible) v.resize(wp / kLanes + 2);
    capacity = wp;
  }
};

Scratch& scratch(int wp) {
  thread_local Scratch s;
  s.reserve(wp);
  return s;
}

// The flat (floor or ceiling) of one row: coordinates at column x are (ix0 + bx*x, iy0 + by*x).
struct FlatRow {
  uint32_t ix0, bx, iy0, by;
  uint32_t low_mask, grout;  // tile-local coordinate mask and grout width (fixed point)
  int tile_shift;            // kFlatFrac + tile log2
  const uint32_t* palette;   // 16 entries
};

// The per-column arrays a background row reads, as plain pointers; the row kernels take a
// copy, so that stores through their `__restrict` output cannot make the compiler reload them.
struct WallColumns {
  const int32_t *top, *bottom, *v0, *dv, *mortar_threshold;
  const uint32_t *c0, *c1, *c2, *c3, *mortar;
};

WallColumns wall_columns(const Scratch& f) {
  return {f.top.get(),       f.bottom.get(),    f.v0.get(),        f.dv.get(),        f.mortar_threshold.get(),
          f.course[0].get(), f.course[1].get(), f.course[2].get(), f.course[3].get(), f.mortar.get()};
}

// A sprite as placed in this frame.
struct SpriteDraw {
  double depth = 0;
  int slot = 0;
  int x0 = 0, x1 = 0, y0 = 0, y1 = 0;  // screen rectangle, clipped
  double top = 0, rows_per_texel_inv = 0;
  const SpriteImage* image = nullptr;
  uint32_t shade = 256;
  const int32_t* colmap = nullptr;   // texel column of each screen column in [x0, x1)
  const uint16_t* visible = nullptr; // bit per column, 16 per word from x0: nearer than the wall
  bool narrow = false;               // < 2 texels per column: 16 columns span < 32 texels
};

inline uint32_t shade_texel(uint32_t t, uint32_t s) {
  return ((((t & 0xFF00FFu) * s) >> 8) & 0xFF00FFu) | ((((t & 0xFF00u) * s) >> 8) & 0xFF00u);
}

// ---- plain kernels (the reference; used where no vector kernel is compiled in) ----

// Branch-free, with both the wall's and the flat's colour worked out for every pixel and one
// chosen, so that the compiler vectorises it where no hand-written kernel is compiled in.
void background_row_plain(const WallColumns w, const FlatRow& r, int wp, int y, uint32_t* __restrict out) {
  const auto [top, bottom, v0, dv, mortar_threshold, c0, c1, c2, c3, mortar] = w;
  const uint32_t* __restrict palette = r.palette;
  const uint32_t ix0 = r.ix0, bx = r.bx, iy0 = r.iy0, by = r.by, low_mask = r.low_mask, grout = r.grout;
  const int tile_shift = r.tile_shift;
  for (int x = 0; x < wp; ++x) {
    const uint32_t v = static_cast<uint32_t>(v0[x]) + static_cast<uint32_t>(dv[x]) * static_cast<uint32_t>(y);
    const uint32_t course = (v >> (kWallFrac + textures::kBrickHeightLog2)) & 3;
    const bool is_mortar = (v & ((1u << (kWallFrac + textures::kBrickHeightLog2)) - 1)) <
                           static_cast<uint32_t>(mortar_threshold[x]);
    const uint32_t brick = course == 0 ? c0[x] : course == 1 ? c1[x] : course == 2 ? c2[x] : c3[x];
    const uint32_t wall = is_mortar ? mortar[x] : brick;
    const uint32_t ix = ix0 + bx * static_cast<uint32_t>(x);
    const uint32_t iy = iy0 + by * static_cast<uint32_t>(x);
    const uint32_t a = ix >> tile_shift, b = iy >> tile_shift;
    uint32_t idx = (a ^ (b << 1) ^ (b >> 2)) & 7;  // one of 8 tile tints, varied along both axes
    idx |= ((ix & low_mask) < grout || (iy & low_mask) < grout) ? 8u : 0u;
    const uint32_t flat = palette[idx];
    out[x] = (top[x] <= y && y < bottom[x]) ? wall : flat;
  }
}

void sprite_row_plain(const SpriteDraw& s, const uint32_t* src, uint32_t* out) {
  for (int x = s.x0; x < s.x1; ++x) {
    const int k = x - s.x0;
    if (!((s.visible[k / kLanes] >> (k % kLanes)) & 1)) continue;
    const uint32_t t = src[s.colmap[x]];
    if (!(t & kTexelOpaque)) continue;
    out[x] = (t & kTexelFullbright) ? t : shade_texel(t, s.shade);
  }
}

void pack_row_plain(const uint32_t* in, int w, uint8_t* out) {
  for (int x = 0; x < w; ++x) {
    out[3 * x] = static_cast<uint8_t>(in[x]);
    out[3 * x + 1] = static_cast<uint8_t>(in[x] >> 8);
    out[3 * x + 2] = static_cast<uint8_t>(in[x] >> 16);
  }
}

#ifdef RAYGATE_RENDER_AVX512
// ---- AVX-512 kernels: 16 pixels per step, same integer arithmetic as the plain ones ----

// One row's flat: world coordinates of the 16 lanes, advanced one block at a time.
struct FlatLanes {
  __m512i ix, iy, step_x, step_y, low, grout, palette;
  __m128i shift;

  explicit FlatLanes(const FlatRow& r) {
    const __m512i lanes = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    ix = _mm512_add_epi32(_mm512_set1_epi32(r.ix0), _mm512_mullo_epi32(_mm512_set1_epi32(r.bx), lanes));
    iy = _mm512_add_epi32(_mm512_set1_epi32(r.iy0), _mm512_mullo_epi32(_mm512_set1_epi32(r.by), lanes));
    step_x = _mm512_set1_epi32(r.bx * kLanes);
    step_y = _mm512_set1_epi32(r.by * kLanes);
    low = _mm512_set1_epi32(r.low_mask);
    grout = _mm512_set1_epi32(r.grout);
    palette = _mm512_loadu_si512(r.palette);
    shift = _mm_cvtsi32_si128(r.tile_shift);
  }
  __m512i colour() const {
    const __m512i a = _mm512_srl_epi32(ix, shift), b = _mm512_srl_epi32(iy, shift);
    __m512i idx = _mm512_xor_si512(a, _mm512_xor_si512(_mm512_slli_epi32(b, 1), _mm512_srli_epi32(b, 2)));
    idx = _mm512_and_si512(idx, _mm512_set1_epi32(7));
    const __mmask16 g = _mm512_cmplt_epu32_mask(_mm512_and_si512(ix, low), grout) |
                        _mm512_cmplt_epu32_mask(_mm512_and_si512(iy, low), grout);
    idx = _mm512_mask_or_epi32(idx, g, idx, _mm512_set1_epi32(8));
    return _mm512_permutexvar_epi32(idx, palette);
  }
  void advance() {
    ix = _mm512_add_epi32(ix, step_x);
    iy = _mm512_add_epi32(iy, step_y);
  }
};

void background_row_simd(const WallColumns w, const FlatRow& r, int wp, int y, uint32_t* __restrict out) {
  const auto [top, bottom, v0, dv, mortar_threshold, c0, c1, c2, c3, mortar] = w;
  const __m512i yv = _mm512_set1_epi32(y);
  const __m512i course_low = _mm512_set1_epi32((1u << (kWallFrac + textures::kBrickHeightLog2)) - 1);
  const __m512i course_bit0 = _mm512_set1_epi32(1u << (kWallFrac + textures::kBrickHeightLog2));
  const __m512i course_bit1 = _mm512_set1_epi32(2u << (kWallFrac + textures::kBrickHeightLog2));
  FlatLanes flat(r);
  for (int x = 0; x < wp; x += kLanes, flat.advance()) {
    // Blocks wholly flat or wholly wall (most of them) compute only that.
    const __mmask16 wall = _mm512_cmple_epi32_mask(_mm512_load_si512(top + x), yv) &
                           _mm512_cmpgt_epi32_mask(_mm512_load_si512(bottom + x), yv);
    __m512i colour = _mm512_setzero_si512();
    if (wall != 0xFFFF) colour = flat.colour();
    if (wall) {
      const __m512i v = _mm512_add_epi32(_mm512_load_si512(v0 + x), _mm512_mullo_epi32(_mm512_load_si512(dv + x), yv));
      const __mmask16 b0 = _mm512_test_epi32_mask(v, course_bit0), b1 = _mm512_test_epi32_mask(v, course_bit1);
      const __m512i c01 = _mm512_mask_blend_epi32(b0, _mm512_load_si512(c0 + x), _mm512_load_si512(c1 + x));
      const __m512i c23 = _mm512_mask_blend_epi32(b0, _mm512_load_si512(c2 + x), _mm512_load_si512(c3 + x));
      const __mmask16 m =
          _mm512_cmplt_epu32_mask(_mm512_and_si512(v, course_low), _mm512_load_si512(mortar_threshold + x));
      const __m512i w = _mm512_mask_blend_epi32(m, _mm512_mask_blend_epi32(b1, c01, c23), _mm512_load_si512(mortar + x));
      colour = _mm512_mask_blend_epi32(wall, colour, w);
    }
    _mm512_store_si512(out + x, colour);
  }
}

void sprite_row_simd(const SpriteDraw& s, const uint32_t* src, uint32_t* out) {
  const __m512i opaque = _mm512_set1_epi32(kTexelOpaque), bright = _mm512_set1_epi32(kTexelFullbright);
  const __m512i rb = _mm512_set1_epi32(0xFF00FF), g = _mm512_set1_epi32(0xFF00);
  const __m512i shade = _mm512_set1_epi32(s.shade);
  const uint16_t* visible = s.visible;
  for (int x = s.x0; x < s.x1; x += kLanes) {
    const __mmask16 valid = *visible++;
    if (!valid) continue;
    const __m512i c = _mm512_loadu_si512(s.colmap + x);
    __m512i t;
    if (s.narrow) {
      // The 16 columns read at most 32 consecutive texels: two loads and a permute.
      const int base = s.colmap[x];
      t = _mm512_permutex2var_epi32(_mm512_loadu_si512(src + base), _mm512_sub_epi32(c, _mm512_set1_epi32(base)),
                                    _mm512_loadu_si512(src + base + kLanes));
    } else {
      t = _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), valid, c, src, 4);
    }
    const __mmask16 draw = _mm512_mask_test_epi32_mask(valid, t, opaque);
    const __m512i lit_rb = _mm512_and_si512(_mm512_srli_epi32(_mm512_mullo_epi32(_mm512_and_si512(t, rb), shade), 8), rb);
    const __m512i lit_g = _mm512_and_si512(_mm512_srli_epi32(_mm512_mullo_epi32(_mm512_and_si512(t, g), shade), 8), g);
    const __m512i lit = _mm512_mask_blend_epi32(_mm512_test_epi32_mask(t, bright), _mm512_or_si512(lit_rb, lit_g), t);
    _mm512_mask_storeu_epi32(out + x, draw, lit);
  }
}

void pack_row_simd(const uint32_t* in, int w, uint8_t* out) {
  // Within each 128-bit lane: 4 pixels -> 12 bytes; then gather the four 12-byte runs.
  const __m512i bytes = _mm512_broadcast_i32x4(_mm_setr_epi8(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1));
  const __m512i dwords = _mm512_setr_epi32(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, 15, 15, 15, 15);
  int x = 0;
  // Full 64-byte stores: the 16 bytes past each block's 48 are rewritten by the next block
  // (masked stores are slower). The row's last block is masked so nothing past it is touched.
  for (; x + 2 * kLanes <= w; x += kLanes)
    _mm512_storeu_si512(out + 3 * x, _mm512_permutexvar_epi32(dwords, _mm512_shuffle_epi8(_mm512_load_si512(in + x), bytes)));
  for (; x + kLanes <= w; x += kLanes) {
    const __m512i p = _mm512_permutexvar_epi32(dwords, _mm512_shuffle_epi8(_mm512_load_si512(in + x), bytes));
    _mm512_mask_storeu_epi8(out + 3 * x, (uint64_t{1} << 48) - 1, p);
  }
  if (x < w) {
    const __m512i p = _mm512_permutexvar_epi32(dwords, _mm512_shuffle_epi8(_mm512_load_si512(in + x), bytes));
    _mm512_mask_storeu_epi8(out + 3 * x, (uint64_t{1} << (3 * (w - x))) - 1, p);
  }
}
#endif

#ifdef RAYGATE_RENDER_AVX2
// ---- AVX2 row kernels: 8 pixels per step, the plain kernels' integers ----

// Unsigned a < b on 32-bit lanes (AVX2 compares signed only): flip the sign bits.
inline __m256i less_unsigned(__m256i a, __m256i b) {
  const __m256i sign = _mm256_set1_epi32(static_cast<int>(0x80000000u));
  return _mm256_cmpgt_epi32(_mm256_xor_si256(b, sign), _mm256_xor_si256(a, sign));
}

void background_row_avx2(const WallColumns w, const FlatRow& r, int wp, int y, uint32_t* __restrict out) {
  const auto load = [](const void* p) { return _mm256_loadu_si256(static_cast<const __m256i*>(p)); };
  const auto [top, bottom, v0, dv, mortar_threshold, c0, c1, c2, c3, mortar] = w;
  constexpr int kStep = 8;
  const __m256i lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  __m256i ix = _mm256_add_epi32(_mm256_set1_epi32(r.ix0), _mm256_mullo_epi32(_mm256_set1_epi32(r.bx), lanes));
  __m256i iy = _mm256_add_epi32(_mm256_set1_epi32(r.iy0), _mm256_mullo_epi32(_mm256_set1_epi32(r.by), lanes));
  const __m256i step_x = _mm256_set1_epi32(r.bx * kStep), step_y = _mm256_set1_epi32(r.by * kStep);
  const __m128i shift = _mm_cvtsi32_si128(r.tile_shift);
  const __m256i low = _mm256_set1_epi32(r.low_mask), grout = _mm256_set1_epi32(r.grout);
  // The 16-entry palette as two 8-entry halves; bit 3 of the index (grout) picks the half.
  const __m256i palette_low = load(r.palette), palette_high = load(r.palette + 8);
  const __m256i yv = _mm256_set1_epi32(y);
  const __m256i course_low = _mm256_set1_epi32((1u << (kWallFrac + textures::kBrickHeightLog2)) - 1);
  const __m256i course_bit0 = _mm256_set1_epi32(1u << (kWallFrac + textures::kBrickHeightLog2));
  const __m256i course_bit1 = _mm256_set1_epi32(2u << (kWallFrac + textures::kBrickHeightLog2));
  for (int x = 0; x < wp; x += kStep) {
    const __m256i wall = _mm256_andnot_si256(_mm256_cmpgt_epi32(load(top + x), yv),
                                             _mm256_cmpgt_epi32(load(bottom + x), yv));
    // Blocks wholly flat or wholly wall (most of them) compute only that.
    const int wall_lanes = _mm256_movemask_ps(_mm256_castsi256_ps(wall));
    __m256i colour = _mm256_setzero_si256();
    if (wall_lanes != 0xFF) {
      const __m256i a = _mm256_srl_epi32(ix, shift), b = _mm256_srl_epi32(iy, shift);
      const __m256i tint = _mm256_xor_si256(a, _mm256_xor_si256(_mm256_slli_epi32(b, 1), _mm256_srli_epi32(b, 2)));
      const __m256i in_grout = _mm256_or_si256(less_unsigned(_mm256_and_si256(ix, low), grout),
                                               less_unsigned(_mm256_and_si256(iy, low), grout));
      // vpermd reads the index's low 3 bits: the tint.
      colour = _mm256_blendv_epi8(_mm256_permutevar8x32_epi32(palette_low, tint),
                                  _mm256_permutevar8x32_epi32(palette_high, tint), in_grout);
    }
    if (wall_lanes) {
      const __m256i v = _mm256_add_epi32(load(v0 + x), _mm256_mullo_epi32(load(dv + x), yv));
      const __m256i b0 = _mm256_cmpeq_epi32(_mm256_and_si256(v, course_bit0), course_bit0);
      const __m256i b1 = _mm256_cmpeq_epi32(_mm256_and_si256(v, course_bit1), course_bit1);
      const __m256i c01 = _mm256_blendv_epi8(load(c0 + x), load(c1 + x), b0);
      const __m256i c23 = _mm256_blendv_epi8(load(c2 + x), load(c3 + x), b0);
      const __m256i is_mortar = less_unsigned(_mm256_and_si256(v, course_low), load(mortar_threshold + x));
      const __m256i brick = _mm256_blendv_epi8(_mm256_blendv_epi8(c01, c23, b1), load(mortar + x), is_mortar);
      colour = _mm256_blendv_epi8(colour, brick, wall);
    }
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + x), colour);
    ix = _mm256_add_epi32(ix, step_x);
    iy = _mm256_add_epi32(iy, step_y);
  }
}

// Eight columns per step; the visibility words hold 16 columns, so a step reads half of one.
void sprite_row_avx2(const SpriteDraw& s, const uint32_t* src, uint32_t* out) {
  constexpr int kStep = 8;
  const __m256i opaque = _mm256_set1_epi32(kTexelOpaque), bright = _mm256_set1_epi32(kTexelFullbright);
  const __m256i rb = _mm256_set1_epi32(0xFF00FF), g = _mm256_set1_epi32(0xFF00);
  const __m256i shade = _mm256_set1_epi32(static_cast<int>(s.shade));
  const __m256i lane_bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128), seven = _mm256_set1_epi32(7);
  for (int x = s.x0, step = 0; x < s.x1; x += kStep, ++step) {
    const int bits = (s.visible[step / 2] >> (step % 2 * kStep)) & 0xFF;
    if (!bits) continue;
    const __m256i valid = _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(bits), lane_bit), lane_bit);
    const __m256i c = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(s.colmap + x));
    __m256i t;
    if (s.narrow) {
      // The 8 columns read at most 16 consecutive texels: two loads, two permutes, a blend.
      const int base = s.colmap[x];
      const __m256i i = _mm256_sub_epi32(c, _mm256_set1_epi32(base));
      const __m256i lo = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(src + base));
      const __m256i hi = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(src + base + kStep));
      t = _mm256_blendv_epi8(_mm256_permutevar8x32_epi32(lo, i), _mm256_permutevar8x32_epi32(hi, i),
                             _mm256_cmpgt_epi32(i, seven));
    } else {
      t = _mm256_mask_i32gather_epi32(_mm256_setzero_si256(), reinterpret_cast<const int*>(src), c, valid, 4);
    }
    const __m256i draw = _mm256_and_si256(valid, _mm256_cmpeq_epi32(_mm256_and_si256(t, opaque), opaque));
    const __m256i lit_rb = _mm256_and_si256(_mm256_srli_epi32(_mm256_mullo_epi32(_mm256_and_si256(t, rb), shade), 8), rb);
    const __m256i lit_g = _mm256_and_si256(_mm256_srli_epi32(_mm256_mullo_epi32(_mm256_and_si256(t, g), shade), 8), g);
    const __m256i lit = _mm256_blendv_epi8(_mm256_or_si256(lit_rb, lit_g), t,
                                           _mm256_cmpeq_epi32(_mm256_and_si256(t, bright), bright));
    _mm256_maskstore_epi32(reinterpret_cast<int*>(out + x), draw, lit);
  }
}

void pack_row_avx2(const uint32_t* in, int w, uint8_t* out) {
  // Within each 128-bit lane: 4 pixels -> 12 bytes; vpermd joins the two runs into 24.
  const __m256i bytes = _mm256_setr_epi8(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1,  //
                                         0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1);
  const __m256i dwords = _mm256_setr_epi32(0, 1, 2, 4, 5, 6, 7, 7);
  int x = 0;
  // Full 32-byte stores: the 8 bytes past each block's 24 are rewritten by the next block, and
  // the last blocks go through the plain kernel so that nothing past the row is touched.
  for (; x + 11 <= w; x += 8) {
    const __m256i p = _mm256_shuffle_epi8(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(in + x)), bytes);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + 3 * x), _mm256_permutevar8x32_epi32(p, dwords));
  }
  pack_row_plain(in + x, w - x, out + 3 * x);
}
#endif

bool use_simd() {
#if defined(RAYGATE_RENDER_AVX512) || defined(RAYGATE_RENDER_AVX2)
  // RAYGATE_RENDER_PLAIN=1 selects the plain kernels (tests compare the two paths).
  const char* plain = std::getenv("RAYGATE_RENDER_PLAIN");
  return !(plain && plain[0] == '1');
#else
  return false;
#endif
}

// The first row whose centre (y + 0.5) is at or below `edge`, clamped to [0, h].
inline int32_t first_row_at_or_below(double edge, int h) {
  return static_cast<int32_t>(std::ceil(std::min(std::max(edge - 0.5, 0.0), double(h))));
}

// Which of the four brick tints a brick gets: a hash of its index along the wall, its course
// (mod 4) and the wall.
inline int brick_tint(int32_t brick, int course, int wall) {
  uint32_t h = static_cast<uint32_t>(brick) * 0x9E3779B1u ^ static_cast<uint32_t>(course) * 0x85EBCA77u ^
               static_cast<uint32_t>(wall) * 0xC2B2AE3Du;
  h ^= h >> 15;
  h *= 0x2C1B3C6Du;
  return static_cast<int>((h >> 13) & 3);
}
#if defined(RAYGATE_RENDER_AVX512) || defined(RAYGATE_RENDER_AVX2)
inline __m256i brick_tint(__m256i brick, int course, __m256i wall) {
  __m256i h = _mm256_mullo_epi32(brick, _mm256_set1_epi32(static_cast<int>(0x9E3779B1u)));
  h = _mm256_xor_si256(h, _mm256_set1_epi32(static_cast<int>(static_cast<uint32_t>(course) * 0x85EBCA77u)));
  h = _mm256_xor_si256(h, _mm256_mullo_epi32(wall, _mm256_set1_epi32(static_cast<int>(0xC2B2AE3Du))));
  h = _mm256_xor_si256(h, _mm256_srli_epi32(h, 15));
  h = _mm256_mullo_epi32(h, _mm256_set1_epi32(0x2C1B3C6D));
  return _mm256_and_si256(_mm256_srli_epi32(h, 13), _mm256_set1_epi32(3));
}
#endif

// Round to fixed point (half away from zero), clamped to int32; no libm call.
inline int32_t fixed(double v, int frac) {
  const double s = std::min(std::max(v * (1 << frac), -2.0e9), 2.0e9);
  return static_cast<int32_t>(s + std::copysign(0.5, s));
}


}  // namespace

struct Renderer::Impl {
  EnvConfig config;
  int W = 0, H = 0, Wp = 0;
  double focal = 0, centre_y = 0;
  bool simd = false;
  std::vector<double> column_offset;  // (x + 0.5 - W/2) / focal: the ray's sideways slope
  // Per row: the flat's distance along the view direction, its palette and grout width.
  std::vector<double> row_distance;
  std::vector<uint8_t> row_is_floor;
  Aligned<uint32_t> row_palette;  // H x 16
  std::vector<uint32_t> row_grout;
  std::vector<uint32_t> wall_table;  // [side][level][entry]
  std::vector<uint8_t> level_at;     // light level by distance, in steps of 1/kLevelSteps
  std::vector<int> level_at32;       // the same, as gather wants it
  double inv_focal = 0;
  static constexpr double kLevelSteps = 4;
  static constexpr double kMortarCap = (1 << textures::kBrickHeightLog2) / 2.0;
  std::vector<std::shared_ptr<const Sprite>> sprites;  // by object id

  Impl(const EnvConfig& c, const Catalog& catalog) : config(c) {
    config.validate();
    W = c.width;
    H = c.height;
    Wp = padded(W);
    simd = use_simd();
    focal = 0.5 * W / std::tan(c.fov_degrees * kPi / 360);
    inv_focal = 1 / focal;
    centre_y = 0.5 * H;
    column_offset.resize(Wp);
    for (int x = 0; x < Wp; ++x) column_offset[x] = (x + 0.5 - 0.5 * W) / focal;

    const double far = 2 * std::sqrt(2.0) * c.room_size;  // beyond this a flat is behind a wall
    row_distance.resize(H);
    row_is_floor.resize(H);
    row_grout.resize(H);
    row_palette.resize(static_cast<size_t>(H) * 16);
    for (int y = 0; y < H; ++y) {
      const double dy = y + 0.5 - centre_y;
      const bool floor = dy > 0;
      const double plane = floor ? c.eye_height : c.wall_height - c.eye_height;
      const double d = dy == 0 ? far : std::min(far, plane * focal / std::abs(dy));
      row_distance[y] = d;
      row_is_floor[y] = floor;
      // A pixel's footprint on the plane: across the row and between rows.
      const double footprint = std::max(d / focal, d * d / (plane * focal));
      const int tile_log2 = floor ? textures::kFloorTileLog2 : textures::kCeilingTileLog2;
      const double grout = std::clamp(0.9 * footprint, textures::kGrout, (1 << tile_log2) / 4.0);
      row_grout[y] = static_cast<uint32_t>(fixed(grout, kFlatFrac));
      const double fade = std::clamp((footprint - 3.0) / 9.0, 0.0, 1.0);
      const double l = textures::light(d);
      const auto p = floor ? textures::floor_palette(l, fade) : textures::ceiling_palette(l, fade);
      std::copy(p.begin(), p.end(), row_palette.get() + 16 * y);
    }
    wall_table.resize(2 * textures::kLightLevels * textures::kWallEntries);
    for (int side = 0; side < 2; ++side)
      for (int level = 0; level < textures::kLightLevels; ++level)
        for (int e = 0; e < textures::kWallEntries; ++e)
          wall_table[(side * textures::kLightLevels + level) * textures::kWallEntries + e] =
              textures::wall_colour(side, level, e);
    level_at.resize(static_cast<size_t>(far * kLevelSteps) + 2);
    for (size_t i = 0; i < level_at.size(); ++i)
      level_at[i] = static_cast<uint8_t>(textures::light_level(textures::light((i + 0.5) / kLevelSteps)));
    level_at32.assign(level_at.begin(), level_at.end());
    for (const auto& kind : catalog.objects()) sprites.push_back(sprite_of(kind, kTexelsPerUnit));
  }

  // Per column: the ray dir + right * offset meets the nearer of an x-wall (x = 0 or room)
  // and a y-wall at distance t along the view direction (the ray's forward part is 1, so t
  // is the perpendicular distance: no fisheye). Its wall-space footprint per column is
  // t / (focal * |ray component normal to that wall|), which sets the mortar line widths.
  void columns_plain(const Pose& pose, Scratch& f) const {
    const double dir_x = std::cos(pose.heading), dir_y = std::sin(pose.heading);
    const double right_x = dir_y, right_y = -dir_x;
    const double S = config.room_size, wall_h = config.wall_height, eye = config.eye_height;
    for (int x = 0; x < Wp; ++x) {
      double rx = dir_x + right_x * column_offset[x], ry = dir_y + right_y * column_offset[x];
      if (rx >= 0) rx = std::max(rx, 1e-30);
      if (ry >= 0) ry = std::max(ry, 1e-30);
      const double tx = (rx > 0 ? S - pose.x : -pose.x) / rx, ty = (ry > 0 ? S - pose.y : -pose.y) / ry;
      const bool x_wall = tx < ty;
      const double t = std::max(x_wall ? tx : ty, 0.01);
      const double u = x_wall ? pose.y + t * ry : pose.x + t * rx;
      const double perp = x_wall ? std::abs(rx) : std::abs(ry);
      const int side = x_wall ? 0 : 1, wall = x_wall ? (rx > 0 ? 1 : 0) : (ry > 0 ? 3 : 2);
      f.depth[x] = t;
      const double scale = focal / t, step = t * inv_focal;  // step: wall units per row
      f.top[x] = first_row_at_or_below(centre_y - (wall_h - eye) * scale, H);
      f.bottom[x] = first_row_at_or_below(centre_y + eye * scale, H);
      f.dv[x] = fixed(step, kWallFrac);
      f.v0[x] = fixed((0.5 - centre_y) * step + wall_h - eye, kWallFrac);
      f.mortar_threshold[x] = fixed(std::min(std::max(0.9 * step, textures::kMortar), kMortarCap), kWallFrac);
      const double mortar_width = std::max(0.9 * std::min(step / perp, 8.0), textures::kMortar);
      // In double before converting: a pose far outside the room must not overflow the index.
      const int level = level_at[static_cast<int>(std::min(t * kLevelSteps, double(level_at.size() - 1)))];
      const uint32_t* table = &wall_table[(side * textures::kLightLevels + level) * textures::kWallEntries];
      for (int course = 0; course < 4; ++course) {
        const double uu = u + (course & 1) * (textures::kBrickWidth / 2);
        const double brick = std::floor(uu * (1.0 / textures::kBrickWidth));
        const double in_brick = uu - brick * textures::kBrickWidth;
        const int entry = in_brick < mortar_width ? 4 : brick_tint(static_cast<int32_t>(brick), course, wall);
        f.course[course][x] = table[entry];
      }
      f.mortar[x] = table[4];
    }
    for (int x = W; x < Wp; ++x) f.top[x] = f.bottom[x] = 0;  // padding: never stored
  }

#ifdef RAYGATE_RENDER_AVX512
  // The same, eight columns at a time.
  void columns_simd(const Pose& pose, Scratch& f) const {
    const double cos_h = std::cos(pose.heading), sin_h = std::sin(pose.heading);
    const __m512d dir_x = _mm512_set1_pd(cos_h), dir_y = _mm512_set1_pd(sin_h);
    const __m512d right_x = _mm512_set1_pd(sin_h), right_y = _mm512_set1_pd(-cos_h);
    const double S = config.room_size, wall_h = config.wall_height, eye = config.eye_height;
    const __m512d zero = _mm512_setzero_pd(), tiny = _mm512_set1_pd(1e-30);
    const __m512d east = _mm512_set1_pd(S - pose.x), west = _mm512_set1_pd(-pose.x);
    const __m512d north = _mm512_set1_pd(S - pose.y), south = _mm512_set1_pd(-pose.y);
    const __m512d px = _mm512_set1_pd(pose.x), py = _mm512_set1_pd(pose.y);
    const __m512d near = _mm512_set1_pd(0.01), f_v = _mm512_set1_pd(focal), inv_f = _mm512_set1_pd(inv_focal);
    const __m512d cy = _mm512_set1_pd(centre_y), above = _mm512_set1_pd(wall_h - eye), below = _mm512_set1_pd(eye);
    const __m512d half = _mm512_set1_pd(0.5), h_v = _mm512_set1_pd(H);
    const __m512d v_first = _mm512_set1_pd(0.5 - centre_y), v_add = _mm512_set1_pd(wall_h - eye);
    const __m512d wall_one = _mm512_set1_pd(1 << kWallFrac), nine = _mm512_set1_pd(0.9);
    const __m512d mortar_min = _mm512_set1_pd(textures::kMortar), mortar_cap = _mm512_set1_pd(kMortarCap);
    const __m512d eight = _mm512_set1_pd(8.0), levels_per_unit = _mm512_set1_pd(kLevelSteps);
    const __m512d brick_w = _mm512_set1_pd(textures::kBrickWidth), inv_brick = _mm512_set1_pd(1.0 / textures::kBrickWidth);
    const __m512d half_brick = _mm512_set1_pd(textures::kBrickWidth / 2);
    const __m512d last_level = _mm512_set1_pd(static_cast<double>(level_at32.size() - 1));
    const __m256i entries = _mm256_set1_epi32(textures::kWallEntries), levels = _mm256_set1_epi32(textures::kLightLevels);
    const __m256i one = _mm256_set1_epi32(1), two = _mm256_set1_epi32(2), three = _mm256_set1_epi32(3);
    const __m256i four = _mm256_set1_epi32(4);
    const int* level_table = level_at32.data();
    const int* colours = reinterpret_cast<const int*>(wall_table.data());
    constexpr int kNearest = _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC;
    constexpr int kUp = _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC;
    constexpr int kDown = _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC;
    for (int x = 0; x < Wp; x += 8) {
      const __m512d off = _mm512_loadu_pd(column_offset.data() + x);
      __m512d rx = _mm512_add_pd(dir_x, _mm512_mul_pd(right_x, off));
      __m512d ry = _mm512_add_pd(dir_y, _mm512_mul_pd(right_y, off));
      rx = _mm512_mask_max_pd(rx, _mm512_cmp_pd_mask(rx, zero, _CMP_GE_OQ), rx, tiny);
      ry = _mm512_mask_max_pd(ry, _mm512_cmp_pd_mask(ry, zero, _CMP_GE_OQ), ry, tiny);
      const __mmask8 rx_pos = _mm512_cmp_pd_mask(rx, zero, _CMP_GT_OQ), ry_pos = _mm512_cmp_pd_mask(ry, zero, _CMP_GT_OQ);
      const __m512d tx = _mm512_div_pd(_mm512_mask_blend_pd(rx_pos, west, east), rx);
      const __m512d ty = _mm512_div_pd(_mm512_mask_blend_pd(ry_pos, south, north), ry);
      const __mmask8 x_wall = _mm512_cmp_pd_mask(tx, ty, _CMP_LT_OQ);
      const __m512d t = _mm512_max_pd(_mm512_mask_blend_pd(x_wall, ty, tx), near);
      _mm512_store_pd(f.depth.get() + x, t);
      const __m512d u = _mm512_mask_blend_pd(x_wall, _mm512_add_pd(px, _mm512_mul_pd(t, rx)), _mm512_add_pd(py, _mm512_mul_pd(t, ry)));
      const __m512d perp = _mm512_abs_pd(_mm512_mask_blend_pd(x_wall, ry, rx));
      const __m512d scale = _mm512_div_pd(f_v, t), step = _mm512_mul_pd(t, inv_f);
      auto first_row = [&](__m512d edge) {
        const __m512d e = _mm512_min_pd(_mm512_max_pd(_mm512_sub_pd(edge, half), zero), h_v);
        return _mm512_cvt_roundpd_epi32(e, kUp);
      };
      _mm256_store_si256(reinterpret_cast<__m256i*>(f.top.get() + x), first_row(_mm512_sub_pd(cy, _mm512_mul_pd(above, scale))));
      _mm256_store_si256(reinterpret_cast<__m256i*>(f.bottom.get() + x), first_row(_mm512_add_pd(cy, _mm512_mul_pd(below, scale))));
      auto to_wall_fixed = [&](__m512d v) { return _mm512_cvt_roundpd_epi32(_mm512_mul_pd(v, wall_one), kNearest); };
      _mm256_store_si256(reinterpret_cast<__m256i*>(f.dv.get() + x), to_wall_fixed(step));
      _mm256_store_si256(reinterpret_cast<__m256i*>(f.v0.get() + x),
                         to_wall_fixed(_mm512_add_pd(_mm512_mul_pd(v_first, step), v_add)));
      _mm256_store_si256(reinterpret_cast<__m256i*>(f.mortar_threshold.get() + x),
                         to_wall_fixed(_mm512_min_pd(_mm512_max_pd(_mm512_mul_pd(nine, step), mortar_min), mortar_cap)));
      const __m512d mortar_width =
          _mm512_max_pd(_mm512_mul_pd(nine, _mm512_min_pd(_mm512_div_pd(step, perp), eight)), mortar_min);
      // Palette row: (side * levels + level) * entries.
      // Clamped in double before converting: a pose far outside the room must not overflow.
      const __m256i level_index = _mm512_cvttpd_epi32(_mm512_min_pd(_mm512_mul_pd(t, levels_per_unit), last_level));
      const __m256i level = _mm256_i32gather_epi32(level_table, level_index, 4);
      const __m256i side = _mm256_mask_blend_epi32(x_wall, one, _mm256_setzero_si256());
      const __m256i base = _mm256_mullo_epi32(_mm256_add_epi32(_mm256_mullo_epi32(side, levels), level), entries);
      const __m256i wall = _mm256_mask_blend_epi32(x_wall, _mm256_mask_blend_epi32(ry_pos, two, three),
                                                   _mm256_mask_blend_epi32(rx_pos, _mm256_setzero_si256(), one));
      _mm256_store_si256(reinterpret_cast<__m256i*>(f.mortar.get() + x),
                         _mm256_i32gather_epi32(colours, _mm256_add_epi32(base, four), 4));
      for (int parity = 0; parity < 2; ++parity) {
        const __m512d uu = parity ? _mm512_add_pd(u, half_brick) : u;
        const __m512d brick = _mm512_roundscale_pd(_mm512_mul_pd(uu, inv_brick), kDown);
        const __m512d in_brick = _mm512_sub_pd(uu, _mm512_mul_pd(brick, brick_w));
        const __mmask8 mortar = _mm512_cmp_pd_mask(in_brick, mortar_width, _CMP_LT_OQ);
        const __m256i b = _mm512_cvttpd_epi32(brick);
        for (int course = parity; course < 4; course += 2) {
          const __m256i entry = _mm256_mask_blend_epi32(mortar, brick_tint(b, course, wall), four);
          _mm256_store_si256(reinterpret_cast<__m256i*>(f.course[course].get() + x),
                             _mm256_i32gather_epi32(colours, _mm256_add_epi32(base, entry), 4));
        }
      }
    }
    for (int x = W; x < Wp; ++x) f.top[x] = f.bottom[x] = 0;  // padding: never stored
  }
#endif

#ifdef RAYGATE_RENDER_AVX2
  // The same: the doubles four columns at a time, the palette lookups eight. Every step
  // is the plain kernel's, in its order (the build does not contract a * b + c).
  void columns_avx2(const Pose& pose, Scratch& f) const {
    const double cos_h = std::cos(pose.heading), sin_h = std::sin(pose.heading);
    const __m256d dir_x = _mm256_set1_pd(cos_h), dir_y = _mm256_set1_pd(sin_h);
    const __m256d right_x = _mm256_set1_pd(sin_h), right_y = _mm256_set1_pd(-cos_h);
    const double S = config.room_size;
    const __m256d zero = _mm256_setzero_pd(), tiny = _mm256_set1_pd(1e-30), sign = _mm256_set1_pd(-0.0);
    const __m256d east = _mm256_set1_pd(S - pose.x), west = _mm256_set1_pd(-pose.x);
    const __m256d north = _mm256_set1_pd(S - pose.y), south = _mm256_set1_pd(-pose.y);
    const __m256d px = _mm256_set1_pd(pose.x), py = _mm256_set1_pd(pose.y);
    const __m256d near = _mm256_set1_pd(0.01), f_v = _mm256_set1_pd(focal), inv_f = _mm256_set1_pd(inv_focal);
    const __m256d cy = _mm256_set1_pd(centre_y), above = _mm256_set1_pd(config.wall_height - config.eye_height);
    const __m256d wall_h = _mm256_set1_pd(config.wall_height), eye = _mm256_set1_pd(config.eye_height);
    const __m256d half = _mm256_set1_pd(0.5), h_v = _mm256_set1_pd(H), v_first = _mm256_set1_pd(0.5 - centre_y);
    const __m256d wall_one = _mm256_set1_pd(1 << kWallFrac), nine = _mm256_set1_pd(0.9);
    const __m256d fixed_min = _mm256_set1_pd(-2.0e9), fixed_max = _mm256_set1_pd(2.0e9);
    const __m256d mortar_min = _mm256_set1_pd(textures::kMortar), mortar_cap = _mm256_set1_pd(kMortarCap);
    const __m256d eight = _mm256_set1_pd(8.0), levels_per_unit = _mm256_set1_pd(kLevelSteps);
    const __m256d brick_w = _mm256_set1_pd(textures::kBrickWidth), inv_brick = _mm256_set1_pd(1.0 / textures::kBrickWidth);
    const __m256d half_brick = _mm256_set1_pd(textures::kBrickWidth / 2);
    const __m256d last_level = _mm256_set1_pd(static_cast<double>(level_at32.size() - 1));
    const __m256i entries = _mm256_set1_epi32(textures::kWallEntries), levels = _mm256_set1_epi32(textures::kLightLevels);
    const __m256i one = _mm256_set1_epi32(1), two = _mm256_set1_epi32(2), three = _mm256_set1_epi32(3);
    const __m256i four = _mm256_set1_epi32(4), lane_bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    const int* level_table = level_at32.data();
    const int* colours = reinterpret_cast<const int*>(wall_table.data());
    // fixed(v, kWallFrac): clamped, then rounded half away from zero.
    const auto to_wall_fixed = [&](__m256d v) {
      const __m256d s = _mm256_min_pd(_mm256_max_pd(_mm256_mul_pd(v, wall_one), fixed_min), fixed_max);
      return _mm256_cvttpd_epi32(_mm256_add_pd(s, _mm256_or_pd(_mm256_and_pd(s, sign), half)));
    };
    const auto first_row = [&](__m256d edge) {
      return _mm256_cvttpd_epi32(_mm256_ceil_pd(_mm256_min_pd(_mm256_max_pd(_mm256_sub_pd(edge, half), zero), h_v)));
    };
    // Two 4-lane double masks as one 8-lane int mask.
    const auto lanes_of = [&](__m256d low, __m256d high) {
      const int bits = _mm256_movemask_pd(low) | _mm256_movemask_pd(high) << 4;
      return _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(bits), lane_bit), lane_bit);
    };
    const auto store4 = [](int32_t* p, __m128i v) { _mm_storeu_si128(reinterpret_cast<__m128i*>(p), v); };
    for (int x = 0; x < Wp; x += 8) {
      __m256d u[2], mortar_width[2], x_wall[2], rx_pos[2], ry_pos[2];
      __m128i level_index[2];
      for (int h = 0; h < 2; ++h) {
        const int c = x + 4 * h;
        const __m256d off = _mm256_loadu_pd(column_offset.data() + c);
        __m256d rx = _mm256_add_pd(dir_x, _mm256_mul_pd(right_x, off));
        __m256d ry = _mm256_add_pd(dir_y, _mm256_mul_pd(right_y, off));
        rx = _mm256_blendv_pd(rx, _mm256_max_pd(rx, tiny), _mm256_cmp_pd(rx, zero, _CMP_GE_OQ));
        ry = _mm256_blendv_pd(ry, _mm256_max_pd(ry, tiny), _mm256_cmp_pd(ry, zero, _CMP_GE_OQ));
        rx_pos[h] = _mm256_cmp_pd(rx, zero, _CMP_GT_OQ);
        ry_pos[h] = _mm256_cmp_pd(ry, zero, _CMP_GT_OQ);
        const __m256d tx = _mm256_div_pd(_mm256_blendv_pd(west, east, rx_pos[h]), rx);
        const __m256d ty = _mm256_div_pd(_mm256_blendv_pd(south, north, ry_pos[h]), ry);
        x_wall[h] = _mm256_cmp_pd(tx, ty, _CMP_LT_OQ);
        const __m256d t = _mm256_max_pd(_mm256_blendv_pd(ty, tx, x_wall[h]), near);
        _mm256_storeu_pd(f.depth.get() + c, t);
        u[h] = _mm256_blendv_pd(_mm256_add_pd(px, _mm256_mul_pd(t, rx)), _mm256_add_pd(py, _mm256_mul_pd(t, ry)), x_wall[h]);
        const __m256d perp = _mm256_andnot_pd(sign, _mm256_blendv_pd(ry, rx, x_wall[h]));
        const __m256d scale = _mm256_div_pd(f_v, t), step = _mm256_mul_pd(t, inv_f);
        store4(f.top.get() + c, first_row(_mm256_sub_pd(cy, _mm256_mul_pd(above, scale))));
        store4(f.bottom.get() + c, first_row(_mm256_add_pd(cy, _mm256_mul_pd(eye, scale))));
        store4(f.dv.get() + c, to_wall_fixed(step));
        store4(f.v0.get() + c, to_wall_fixed(_mm256_sub_pd(_mm256_add_pd(_mm256_mul_pd(v_first, step), wall_h), eye)));
        store4(f.mortar_threshold.get() + c,
               to_wall_fixed(_mm256_min_pd(_mm256_max_pd(_mm256_mul_pd(nine, step), mortar_min), mortar_cap)));
        mortar_width[h] = _mm256_max_pd(_mm256_mul_pd(nine, _mm256_min_pd(_mm256_div_pd(step, perp), eight)), mortar_min);
        // Clamped in double before converting: a pose far outside the room must not overflow.
        level_index[h] = _mm256_cvttpd_epi32(_mm256_min_pd(_mm256_mul_pd(t, levels_per_unit), last_level));
      }
      const __m256i is_x_wall = lanes_of(x_wall[0], x_wall[1]);
      const __m256i level = _mm256_i32gather_epi32(level_table, _mm256_set_m128i(level_index[1], level_index[0]), 4);
      const __m256i side = _mm256_andnot_si256(is_x_wall, one);
      // Palette row: (side * levels + level) * entries.
      const __m256i base = _mm256_mullo_epi32(_mm256_add_epi32(_mm256_mullo_epi32(side, levels), level), entries);
      const __m256i wall = _mm256_blendv_epi8(_mm256_blendv_epi8(two, three, lanes_of(ry_pos[0], ry_pos[1])),
                                              _mm256_and_si256(lanes_of(rx_pos[0], rx_pos[1]), one), is_x_wall);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(f.mortar.get() + x),
                          _mm256_i32gather_epi32(colours, _mm256_add_epi32(base, four), 4));
      for (int parity = 0; parity < 2; ++parity) {
        __m256d in_mortar[2];
        __m128i brick_index[2];
        for (int h = 0; h < 2; ++h) {
          const __m256d uu = _mm256_add_pd(u[h], parity ? half_brick : zero);
          const __m256d brick = _mm256_floor_pd(_mm256_mul_pd(uu, inv_brick));
          const __m256d in_brick = _mm256_sub_pd(uu, _mm256_mul_pd(brick, brick_w));
          in_mortar[h] = _mm256_cmp_pd(in_brick, mortar_width[h], _CMP_LT_OQ);
          brick_index[h] = _mm256_cvttpd_epi32(brick);
        }
        const __m256i mortar = lanes_of(in_mortar[0], in_mortar[1]);
        const __m256i b = _mm256_set_m128i(brick_index[1], brick_index[0]);
        for (int course = parity; course < 4; course += 2) {
          const __m256i entry = _mm256_blendv_epi8(brick_tint(b, course, wall), four, mortar);
          _mm256_storeu_si256(reinterpret_cast<__m256i*>(f.course[course].get() + x),
                              _mm256_i32gather_epi32(colours, _mm256_add_epi32(base, entry), 4));
        }
      }
    }
    for (int x = W; x < Wp; ++x) f.top[x] = f.bottom[x] = 0;  // padding: never stored
  }
#endif

  void columns(const Pose& pose, Scratch& f) const {
#if defined(RAYGATE_RENDER_AVX512)
    return columns_simd(pose, f);  // on both paths, as it always was: it rounds ties to even
#elif defined(RAYGATE_RENDER_AVX2)
    if (simd) return columns_avx2(pose, f);
#endif
    columns_plain(pose, f);
  }

  // Places the episode's objects in view, sorted far to near; returns how many.
  int place_sprites(const Episode& e, const Pose& pose, Scratch& f, SpriteDraw* out) const {
    const double dir_x = std::cos(pose.heading), dir_y = std::sin(pose.heading);
    const double right_x = dir_y, right_y = -dir_x;
    int n = 0;
    for (int slot = 0; slot < kObjectsPerEpisode; ++slot) {
      const Placement& p = e.objects[slot];
      if (p.object_id < 0 || p.object_id >= static_cast<int>(sprites.size()))
        throw std::invalid_argument("render: object id " + std::to_string(p.object_id) + " is not in the catalog");
      const Sprite& sp = *sprites[p.object_id];
      const double dx = p.x - pose.x, dy = p.y - pose.y;
      const double depth = dx * dir_x + dy * dir_y, side = dx * right_x + dy * right_y;
      if (!(depth >= kNear) || !std::isfinite(side) || !std::isfinite(depth)) continue;  // behind, or not a place
      const double scale = focal / depth;
      const double cx = 0.5 * W + side * scale, half = 0.5 * sp.width * scale;
      const double left = cx - half, right = cx + half;
      const double top = centre_y - (sp.height - config.eye_height) * scale;
      const double bottom = centre_y + config.eye_height * scale;
      SpriteDraw d;
      d.x0 = static_cast<int>(std::clamp(std::ceil(left - 0.5), 0.0, double(W)));
      d.x1 = static_cast<int>(std::clamp(std::ceil(right - 0.5), 0.0, double(W)));
      d.y0 = static_cast<int>(std::clamp(std::ceil(top - 0.5), 0.0, double(H)));
      d.y1 = static_cast<int>(std::clamp(std::ceil(bottom - 0.5), 0.0, double(H)));
      if (d.x0 >= d.x1 || d.y0 >= d.y1) continue;
      // The level whose texels are about one pixel: sharp, and without sparkle when far.
      const double texels_per_pixel = sp.texels_per_unit / scale;
      int level = texels_per_pixel < 2 ? 0 : static_cast<int>(std::floor(std::log2(texels_per_pixel)));
      level = std::min(level, static_cast<int>(sp.levels.size()) - 1);
      d.image = &sp.levels[level];
      d.depth = depth;
      d.slot = slot;
      d.top = top;
      d.rows_per_texel_inv = d.image->height / (bottom - top);
      const double l = textures::light(depth);
      d.shade = static_cast<uint32_t>(std::lround(256 * std::min(1.0, 0.4 + 0.7 * l)));
      int32_t* cm = f.colmap[n].get();
      uint16_t* vis = f.visible[n].get();
      const double cols = d.image->width / (right - left);
      std::fill(vis, vis + (d.x1 - d.x0 + kLanes - 1) / kLanes, 0);
      for (int x = d.x0; x < d.x1; ++x) {
        cm[x] = std::clamp(static_cast<int>(std::floor((x + 0.5 - left) * cols)), 0, d.image->width - 1);
        const int k = x - d.x0;
        if (depth < f.depth[x]) vis[k / kLanes] |= static_cast<uint16_t>(1u << (k % kLanes));
      }
      // Vector loads of a 16-column block may run past x1: keep those lanes in range.
      for (int x = d.x1; x < d.x1 + kLanes; ++x) cm[x] = cm[d.x1 - 1];
      d.colmap = cm;
      d.visible = vis;
      d.narrow = cols < 2;
      out[n++] = d;
    }
    // Far to near (painter's order); insertion sort: at most five.
    for (int i = 1; i < n; ++i)
      for (int j = i; j > 0 && (out[j - 1].depth < out[j].depth ||
                                (out[j - 1].depth == out[j].depth && out[j - 1].slot > out[j].slot)); --j)
        std::swap(out[j - 1], out[j]);
    return n;
  }

  void render(const Episode& e, const Pose& pose, uint8_t* rgb) const {
    if (!std::isfinite(pose.x) || !std::isfinite(pose.y) || !std::isfinite(pose.heading))
      throw std::invalid_argument("render: the pose is not finite");
    Scratch& f = scratch(Wp);
    columns(pose, f);
    SpriteDraw draws[kObjectsPerEpisode];
    const int n = place_sprites(e, pose, f, draws);

    const double dir_x = std::cos(pose.heading), dir_y = std::sin(pose.heading);
    const double right_x = dir_y, right_y = -dir_x;
    const double first = column_offset[0];  // the slope at column 0
    const auto flat_row = [&](int y) {
      const double d = row_distance[y];
      FlatRow r;
      r.ix0 = static_cast<uint32_t>(fixed(pose.x + d * (dir_x + right_x * first), kFlatFrac));
      r.iy0 = static_cast<uint32_t>(fixed(pose.y + d * (dir_y + right_y * first), kFlatFrac));
      r.bx = static_cast<uint32_t>(fixed(d * right_x * inv_focal, kFlatFrac));
      r.by = static_cast<uint32_t>(fixed(d * right_y * inv_focal, kFlatFrac));
      r.tile_shift = kFlatFrac + (row_is_floor[y] ? textures::kFloorTileLog2 : textures::kCeilingTileLog2);
      r.low_mask = (1u << r.tile_shift) - 1;
      r.grout = row_grout[y];
      r.palette = row_palette.get() + 16 * y;
      return r;
    };
    // Sprites over the row's background, then the row packed to RGB.
    const auto finish_row = [&](int y, uint32_t* row) {
      for (int i = 0; i < n; ++i) {
        const SpriteDraw& s = draws[i];
        if (y < s.y0 || y >= s.y1) continue;
        const int tr = std::clamp(static_cast<int>(std::floor((y + 0.5 - s.top) * s.rows_per_texel_inv)), 0,
                                  s.image->height - 1);
        const uint32_t* src = s.image->texels.data() + static_cast<size_t>(tr) * s.image->width;
#if defined(RAYGATE_RENDER_AVX512)
        if (simd) sprite_row_simd(s, src, row);
        else
#elif defined(RAYGATE_RENDER_AVX2)
        if (simd) sprite_row_avx2(s, src, row);
        else
#endif
          sprite_row_plain(s, src, row);
      }
      uint8_t* dst = rgb + static_cast<size_t>(y) * W * 3;
#if defined(RAYGATE_RENDER_AVX512)
      if (simd) pack_row_simd(row, W, dst);
      else
#elif defined(RAYGATE_RENDER_AVX2)
      if (simd) pack_row_avx2(row, W, dst);
      else
#endif
        pack_row_plain(row, W, dst);
    };
    uint32_t* row = f.row.get();
    const WallColumns walls = wall_columns(f);
    for (int y = 0; y < H; ++y) {
      const FlatRow r = flat_row(y);
#if defined(RAYGATE_RENDER_AVX512)
      if (simd) background_row_simd(walls, r, Wp, y, row);
      else
#elif defined(RAYGATE_RENDER_AVX2)
      if (simd) background_row_avx2(walls, r, Wp, y, row);
      else
#endif
        background_row_plain(walls, r, Wp, y, row);
      finish_row(y, row);
    }
  }
};

Renderer::Renderer(const EnvConfig& config, const Catalog& catalog) : impl_(std::make_unique<Impl>(config, catalog)) {}
Renderer::~Renderer() = default;
Renderer::Renderer(Renderer&&) noexcept = default;

void Renderer::render(const Episode& episode, const Pose& pose, uint8_t* rgb) const { impl_->render(episode, pose, rgb); }
int Renderer::width() const { return impl_->W; }
int Renderer::height() const { return impl_->H; }

}  // namespace raygate
