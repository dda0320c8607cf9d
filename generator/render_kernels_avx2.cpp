// The AVX2 kernel set (AVX2 and FMA): 8 pixels per step in the row kernels; the column setup
// does the doubles four columns at a time and the palette lookups eight.
#include <immintrin.h>

#include "generator/render_kernels.hpp"
#include "generator/sprites.hpp"
#include "generator/textures.hpp"

// Everything here is internal: no inline function compiled for AVX2 may be shared with
// (and picked by the linker for) a file compiled for a lesser CPU.
namespace raygate::render {
namespace {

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
void sprite_row_avx2(const SpriteRow& s, const uint32_t* src, uint32_t* out) {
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

inline __m256i brick_tint(__m256i brick, int course, __m256i wall) {
  __m256i h = _mm256_mullo_epi32(brick, _mm256_set1_epi32(static_cast<int>(0x9E3779B1u)));
  h = _mm256_xor_si256(h, _mm256_set1_epi32(static_cast<int>(static_cast<uint32_t>(course) * 0x85EBCA77u)));
  h = _mm256_xor_si256(h, _mm256_mullo_epi32(wall, _mm256_set1_epi32(static_cast<int>(0xC2B2AE3Du))));
  h = _mm256_xor_si256(h, _mm256_srli_epi32(h, 15));
  h = _mm256_mullo_epi32(h, _mm256_set1_epi32(0x2C1B3C6D));
  return _mm256_and_si256(_mm256_srli_epi32(h, 13), _mm256_set1_epi32(3));
}

// columns_plain (render_kernels_plain.cpp), the doubles four columns at a time and the
// palette lookups eight: every step is the plain kernel's, in its order, with its rounding.
void columns_avx2(const ColumnTables& g, const ViewPose& pose, const ColumnArrays& f) {
  const double cos_h = pose.cos_heading, sin_h = pose.sin_heading;
  const int W = g.width, H = g.height, Wp = g.padded_width;
  const double focal = g.focal, inv_focal = g.inv_focal, centre_y = g.centre_y;
  const __m256d dir_x = _mm256_set1_pd(cos_h), dir_y = _mm256_set1_pd(sin_h);
  const __m256d right_x = _mm256_set1_pd(sin_h), right_y = _mm256_set1_pd(-cos_h);
  const double S = g.room_size;
  const __m256d zero = _mm256_setzero_pd(), tiny = _mm256_set1_pd(1e-30), sign = _mm256_set1_pd(-0.0);
  const __m256d east = _mm256_set1_pd(S - pose.x), west = _mm256_set1_pd(-pose.x);
  const __m256d north = _mm256_set1_pd(S - pose.y), south = _mm256_set1_pd(-pose.y);
  const __m256d px = _mm256_set1_pd(pose.x), py = _mm256_set1_pd(pose.y);
  const __m256d near = _mm256_set1_pd(0.01), f_v = _mm256_set1_pd(focal), inv_f = _mm256_set1_pd(inv_focal);
  const __m256d cy = _mm256_set1_pd(centre_y), above = _mm256_set1_pd(g.wall_height - g.eye_height);
  const __m256d wall_h = _mm256_set1_pd(g.wall_height), eye = _mm256_set1_pd(g.eye_height);
  const __m256d half = _mm256_set1_pd(0.5), h_v = _mm256_set1_pd(H), v_first = _mm256_set1_pd(0.5 - centre_y);
  const __m256d wall_one = _mm256_set1_pd(1 << kWallFrac), nine = _mm256_set1_pd(0.9);
  const __m256d fixed_min = _mm256_set1_pd(-2.0e9), fixed_max = _mm256_set1_pd(2.0e9);
  const __m256d mortar_min = _mm256_set1_pd(textures::kMortar), mortar_cap = _mm256_set1_pd(kMortarCap);
  const __m256d eight = _mm256_set1_pd(8.0), levels_per_unit = _mm256_set1_pd(kLevelSteps);
  const __m256d brick_w = _mm256_set1_pd(textures::kBrickWidth), inv_brick = _mm256_set1_pd(1.0 / textures::kBrickWidth);
  const __m256d half_brick = _mm256_set1_pd(textures::kBrickWidth / 2);
  const __m256d last_level = _mm256_set1_pd(static_cast<double>(g.level_count - 1));
  const __m256i entries = _mm256_set1_epi32(textures::kWallEntries), levels = _mm256_set1_epi32(textures::kLightLevels);
  const __m256i one = _mm256_set1_epi32(1), two = _mm256_set1_epi32(2), three = _mm256_set1_epi32(3);
  const __m256i four = _mm256_set1_epi32(4), lane_bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
  const int* level_table = g.level_at32;
  const int* colours = reinterpret_cast<const int*>(g.wall_table);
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
      const __m256d off = _mm256_loadu_pd(g.column_offset + c);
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
      _mm256_storeu_pd(f.depth + c, t);
      u[h] = _mm256_blendv_pd(_mm256_add_pd(px, _mm256_mul_pd(t, rx)), _mm256_add_pd(py, _mm256_mul_pd(t, ry)), x_wall[h]);
      const __m256d perp = _mm256_andnot_pd(sign, _mm256_blendv_pd(ry, rx, x_wall[h]));
      const __m256d scale = _mm256_div_pd(f_v, t), step = _mm256_mul_pd(t, inv_f);
      store4(f.top + c, first_row(_mm256_sub_pd(cy, _mm256_mul_pd(above, scale))));
      store4(f.bottom + c, first_row(_mm256_add_pd(cy, _mm256_mul_pd(eye, scale))));
      store4(f.dv + c, to_wall_fixed(step));
      store4(f.v0 + c, to_wall_fixed(_mm256_sub_pd(_mm256_add_pd(_mm256_mul_pd(v_first, step), wall_h), eye)));
      store4(f.mortar_threshold + c,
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
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(f.mortar + x),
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
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(f.course[course] + x),
                            _mm256_i32gather_epi32(colours, _mm256_add_epi32(base, entry), 4));
      }
    }
  }
  for (int x = W; x < Wp; ++x) f.top[x] = f.bottom[x] = 0;  // padding: never stored
}

}  // namespace

const RenderKernels avx2_kernels{"avx2", columns_avx2, background_row_avx2, sprite_row_avx2, pack_row_avx2};

}  // namespace raygate::render
