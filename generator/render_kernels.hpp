#pragma once
// The renderer's kernel sets. A set is the per-frame column setup and the three per-row
// loops (background, sprite, pack) for one instruction set: plain C++, AVX2 or AVX-512,
// each in its own file, compiled with its own flags. The renderer calls them through one
// set's function pointers, chosen once at start-up from the CPU (as Doom's renderer picks
// its column and span functions once). All sets draw the same frames (tested).
//
// The structs below are what the kernels read and write; only the renderer and its tests
// use them.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "generator/textures.hpp"

namespace raygate {

namespace render {

inline constexpr int kLanes = 16;      // column arrays and the row buffer: a multiple of this
inline constexpr int kFlatFrac = 12;   // floor/ceiling world coordinates: 20.12 fixed point
inline constexpr int kWallFrac = 16;   // wall texture height: 16.16 fixed point
inline constexpr double kLevelSteps = 4;  // light level table: entries per world unit of depth
inline constexpr double kMortarCap = (1 << textures::kBrickHeightLog2) / 2.0;

// The camera of one frame.
struct ViewPose {
  double x, y, cos_heading, sin_heading;
};

// What the column kernels read besides the pose: fixed for a renderer's config.
struct ColumnTables {
  int width, height, padded_width;
  double focal, inv_focal, centre_y;
  double room_size, wall_height, eye_height;
  const double* column_offset;  // padded_width: (x + 0.5 - W/2) / focal, the ray's sideways slope
  const uint32_t* wall_table;   // [side][level][entry] shaded wall colours
  const uint8_t* level_at;      // light level by depth, in steps of 1/kLevelSteps
  const int32_t* level_at32;    // the same, as gather wants it
  int level_count;              // entries in level_at
};

// What the column kernels write, padded_width entries each (64-byte aligned).
struct ColumnArrays {
  double* depth;
  int32_t *top, *bottom, *v0, *dv, *mortar_threshold;
  uint32_t* course[4];
  uint32_t* mortar;
};

// The same arrays as a background row reads them; the row kernels take a copy, so that
// stores through their `__restrict` output cannot make the compiler reload them.
struct WallColumns {
  const int32_t *top, *bottom, *v0, *dv, *mortar_threshold;
  const uint32_t *c0, *c1, *c2, *c3, *mortar;
};

// The flat (floor or ceiling) of one row: coordinates at column x are (ix0 + bx*x, iy0 + by*x).
struct FlatRow {
  uint32_t ix0, bx, iy0, by;
  uint32_t low_mask, grout;  // tile-local coordinate mask and grout width (fixed point)
  int tile_shift;            // kFlatFrac + tile log2
  const uint32_t* palette;   // 16 entries
};

// One sprite's columns in this frame, as a sprite row kernel reads them.
struct SpriteRow {
  int x0 = 0, x1 = 0;                 // screen columns, clipped
  const int32_t* colmap = nullptr;    // texel column of each screen column in [x0, x1 + kLanes)
  const uint16_t* visible = nullptr;  // bit per column, 16 per word from x0: nearer than the wall
  uint32_t shade = 256;
  bool narrow = false;                // < 2 texels per column: 16 columns span < 32 texels
};

// Round to fixed point (half away from zero), clamped to int32; no libm call.
inline int32_t fixed(double v, int frac) {
  const double s = std::min(std::max(v * (1 << frac), -2.0e9), 2.0e9);
  return static_cast<int32_t>(s + std::copysign(0.5, s));
}

// The plain packing loop: the AVX2 set packs a row's last pixels with it.
void pack_row_plain(const uint32_t* in, int w, uint8_t* out);

}  // namespace render

struct RenderKernels {
  const char* name;  // "plain", "avx2", "avx512"
  // Per frame: each column's wall hit, rows, texture steps, colours and depth.
  void (*columns)(const render::ColumnTables&, const render::ViewPose&, const render::ColumnArrays&);
  // Per row: the walls and the flat into the row buffer (padded_width pixels).
  void (*background_row)(render::WallColumns, const render::FlatRow&, int padded_width, int y, uint32_t* out);
  // Per row and sprite: the sprite's texel row `texels` over the row buffer.
  void (*sprite_row)(const render::SpriteRow&, const uint32_t* texels, uint32_t* row);
  // Per row: the row buffer packed to `width` RGB pixels.
  void (*pack_row)(const uint32_t* row, int width, uint8_t* rgb);
};

namespace render {
extern const RenderKernels plain_kernels, avx2_kernels, avx512_kernels;
}

// The set the renderer uses by default: the one RAYGATE_RENDER_KERNELS names (plain, avx2
// or avx512), else the fastest this CPU runs. Chosen on first use, then fixed; throws
// std::invalid_argument if the variable names an unknown set or one the CPU lacks.
const RenderKernels& render_kernels();

// The set of that name, or null where this CPU lacks its instructions; throws
// std::invalid_argument for a name that is not plain, avx2 or avx512.
const RenderKernels* render_kernels_named(const std::string& name);

}  // namespace raygate
