// The AVX-512 kernel set (AVX-512 F, BW and VL): 16 pixels per step in the row kernels, eight
// columns per step in the column setup.
// GCC 12 warns inside its own AVX-512 headers (their "undefined" registers).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>

#include "generator/render_kernels.hpp"
#include "generator/sprites.hpp"
#include "generator/textures.hpp"

// Everything here is internal: no inline function compiled for AVX-512 may be shared with
// (and picked by the linker for) a file compiled for a lesser CPU.
namespace raygate::render {
namespace {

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

void background_row_avx512(const WallColumns w, const FlatRow& r, int wp, int y, uint32_t* __restrict out) {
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

void sprite_row_avx512(const SpriteRow& s, const uint32_t* src, uint32_t* out) {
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

void pack_row_avx512(const uint32_t* in, int w, uint8_t* out) {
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

inline __m256i brick_tint(__m256i brick, int course, __m256i wall) {
  __m256i h = _mm256_mullo_epi32(brick, _mm256_set1_epi32(static_cast<int>(0x9E3779B1u)));
  h = _mm256_xor_si256(h, _mm256_set1_epi32(static_cast<int>(static_cast<uint32_t>(course) * 0x85EBCA77u)));
  h = _mm256_xor_si256(h, _mm256_mullo_epi32(wall, _mm256_set1_epi32(static_cast<int>(0xC2B2AE3Du))));
  h = _mm256_xor_si256(h, _mm256_srli_epi32(h, 15));
  h = _mm256_mullo_epi32(h, _mm256_set1_epi32(0x2C1B3C6D));
  return _mm256_and_si256(_mm256_srli_epi32(h, 13), _mm256_set1_epi32(3));
}

// columns_plain (render_kernels_plain.cpp), eight columns at a time. Unlike the other sets it
// rounds fixed-point ties to even, adds wall_height - eye_height in one step and does not
// clamp (the frames recorded on AVX-512 machines come from it), so a column's texture start
// or step can differ from theirs by one unit in 2^16 in rare cases.
void columns_avx512(const ColumnTables& g, const ViewPose& pose, const ColumnArrays& f) {
  const double cos_h = pose.cos_heading, sin_h = pose.sin_heading;
  const int W = g.width, H = g.height, Wp = g.padded_width;
  const double focal = g.focal, inv_focal = g.inv_focal, centre_y = g.centre_y;
  const __m512d dir_x = _mm512_set1_pd(cos_h), dir_y = _mm512_set1_pd(sin_h);
  const __m512d right_x = _mm512_set1_pd(sin_h), right_y = _mm512_set1_pd(-cos_h);
  const double S = g.room_size, wall_h = g.wall_height, eye = g.eye_height;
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
  const __m512d last_level = _mm512_set1_pd(static_cast<double>(g.level_count - 1));
  const __m256i entries = _mm256_set1_epi32(textures::kWallEntries), levels = _mm256_set1_epi32(textures::kLightLevels);
  const __m256i one = _mm256_set1_epi32(1), two = _mm256_set1_epi32(2), three = _mm256_set1_epi32(3);
  const __m256i four = _mm256_set1_epi32(4);
  const int* level_table = g.level_at32;
  const int* colours = reinterpret_cast<const int*>(g.wall_table);
  constexpr int kNearest = _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC;
  constexpr int kUp = _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC;
  constexpr int kDown = _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC;
  for (int x = 0; x < Wp; x += 8) {
    const __m512d off = _mm512_loadu_pd(g.column_offset + x);
    __m512d rx = _mm512_add_pd(dir_x, _mm512_mul_pd(right_x, off));
    __m512d ry = _mm512_add_pd(dir_y, _mm512_mul_pd(right_y, off));
    rx = _mm512_mask_max_pd(rx, _mm512_cmp_pd_mask(rx, zero, _CMP_GE_OQ), rx, tiny);
    ry = _mm512_mask_max_pd(ry, _mm512_cmp_pd_mask(ry, zero, _CMP_GE_OQ), ry, tiny);
    const __mmask8 rx_pos = _mm512_cmp_pd_mask(rx, zero, _CMP_GT_OQ), ry_pos = _mm512_cmp_pd_mask(ry, zero, _CMP_GT_OQ);
    const __m512d tx = _mm512_div_pd(_mm512_mask_blend_pd(rx_pos, west, east), rx);
    const __m512d ty = _mm512_div_pd(_mm512_mask_blend_pd(ry_pos, south, north), ry);
    const __mmask8 x_wall = _mm512_cmp_pd_mask(tx, ty, _CMP_LT_OQ);
    const __m512d t = _mm512_max_pd(_mm512_mask_blend_pd(x_wall, ty, tx), near);
    _mm512_store_pd(f.depth + x, t);
    const __m512d u = _mm512_mask_blend_pd(x_wall, _mm512_add_pd(px, _mm512_mul_pd(t, rx)), _mm512_add_pd(py, _mm512_mul_pd(t, ry)));
    const __m512d perp = _mm512_abs_pd(_mm512_mask_blend_pd(x_wall, ry, rx));
    const __m512d scale = _mm512_div_pd(f_v, t), step = _mm512_mul_pd(t, inv_f);
    auto first_row = [&](__m512d edge) {
      const __m512d e = _mm512_min_pd(_mm512_max_pd(_mm512_sub_pd(edge, half), zero), h_v);
      return _mm512_cvt_roundpd_epi32(e, kUp);
    };
    _mm256_store_si256(reinterpret_cast<__m256i*>(f.top + x), first_row(_mm512_sub_pd(cy, _mm512_mul_pd(above, scale))));
    _mm256_store_si256(reinterpret_cast<__m256i*>(f.bottom + x), first_row(_mm512_add_pd(cy, _mm512_mul_pd(below, scale))));
    auto to_wall_fixed = [&](__m512d v) { return _mm512_cvt_roundpd_epi32(_mm512_mul_pd(v, wall_one), kNearest); };
    _mm256_store_si256(reinterpret_cast<__m256i*>(f.dv + x), to_wall_fixed(step));
    _mm256_store_si256(reinterpret_cast<__m256i*>(f.v0 + x),
                       to_wall_fixed(_mm512_add_pd(_mm512_mul_pd(v_first, step), v_add)));
    _mm256_store_si256(reinterpret_cast<__m256i*>(f.mortar_threshold + x),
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
    _mm256_store_si256(reinterpret_cast<__m256i*>(f.mortar + x),
                       _mm256_i32gather_epi32(colours, _mm256_add_epi32(base, four), 4));
    for (int parity = 0; parity < 2; ++parity) {
      const __m512d uu = parity ? _mm512_add_pd(u, half_brick) : u;
      const __m512d brick = _mm512_roundscale_pd(_mm512_mul_pd(uu, inv_brick), kDown);
      const __m512d in_brick = _mm512_sub_pd(uu, _mm512_mul_pd(brick, brick_w));
      const __mmask8 mortar = _mm512_cmp_pd_mask(in_brick, mortar_width, _CMP_LT_OQ);
      const __m256i b = _mm512_cvttpd_epi32(brick);
      for (int course = parity; course < 4; course += 2) {
        const __m256i entry = _mm256_mask_blend_epi32(mortar, brick_tint(b, course, wall), four);
        _mm256_store_si256(reinterpret_cast<__m256i*>(f.course[course] + x),
                           _mm256_i32gather_epi32(colours, _mm256_add_epi32(base, entry), 4));
      }
    }
  }
  for (int x = W; x < Wp; ++x) f.top[x] = f.bottom[x] = 0;  // padding: never stored
}

}  // namespace

const RenderKernels avx512_kernels{"avx512", columns_avx512, background_row_avx512, sprite_row_avx512, pack_row_avx512};

}  // namespace raygate::render
