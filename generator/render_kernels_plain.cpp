// The plain C++ kernel set: the reference the vector sets match integer for integer, and
// what runs on a CPU without AVX2.
#include <algorithm>
#include <cmath>

#include "generator/render_kernels.hpp"
#include "generator/sprites.hpp"
#include "generator/textures.hpp"

namespace raygate::render {
namespace {

inline uint32_t shade_texel(uint32_t t, uint32_t s) {
  return ((((t & 0xFF00FFu) * s) >> 8) & 0xFF00FFu) | ((((t & 0xFF00u) * s) >> 8) & 0xFF00u);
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

// Per column: the ray dir + right * offset meets the nearer of an x-wall (x = 0 or room)
// and a y-wall at distance t along the view direction (the ray's forward part is 1, so t
// is the perpendicular distance: no fisheye). Its wall-space footprint per column is
// t / (focal * |ray component normal to that wall|), which sets the mortar line widths.
void columns_plain(const ColumnTables& g, const ViewPose& pose, const ColumnArrays& f) {
  const double dir_x = pose.cos_heading, dir_y = pose.sin_heading;
  const double right_x = dir_y, right_y = -dir_x;
  const double S = g.room_size, wall_h = g.wall_height, eye = g.eye_height;
  const double focal = g.focal, inv_focal = g.inv_focal, centre_y = g.centre_y;
  const int H = g.height, W = g.width, Wp = g.padded_width;
  for (int x = 0; x < Wp; ++x) {
    double rx = dir_x + right_x * g.column_offset[x], ry = dir_y + right_y * g.column_offset[x];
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
    const int level = g.level_at[static_cast<int>(std::min(t * kLevelSteps, double(g.level_count - 1)))];
    const uint32_t* table = &g.wall_table[(side * textures::kLightLevels + level) * textures::kWallEntries];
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

// Branch-free, with both the wall's and the flat's colour worked out for every pixel and one
// chosen, so that the compiler can vectorise it.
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

void sprite_row_plain(const SpriteRow& s, const uint32_t* src, uint32_t* out) {
  for (int x = s.x0; x < s.x1; ++x) {
    const int k = x - s.x0;
    if (!((s.visible[k / kLanes] >> (k % kLanes)) & 1)) continue;
    const uint32_t t = src[s.colmap[x]];
    if (!(t & kTexelOpaque)) continue;
    out[x] = (t & kTexelFullbright) ? t : shade_texel(t, s.shade);
  }
}

}  // namespace

void pack_row_plain(const uint32_t* in, int w, uint8_t* out) {
  for (int x = 0; x < w; ++x) {
    out[3 * x] = static_cast<uint8_t>(in[x]);
    out[3 * x + 1] = static_cast<uint8_t>(in[x] >> 8);
    out[3 * x + 2] = static_cast<uint8_t>(in[x] >> 16);
  }
}

const RenderKernels plain_kernels{"plain", columns_plain, background_row_plain, sprite_row_plain, pack_row_plain};

}  // namespace raygate::render
