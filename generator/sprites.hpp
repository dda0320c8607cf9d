#pragma once
// Procedural object sprites: each object is drawn from its type's shape and its colour
// into pre-rasterised bitmaps (a chain of halving resolutions), so the renderer only picks
// a level, scales by column and row, and copies. No game assets.
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "generator/catalog.hpp"

namespace raygate {

// A texel is 0xFFBBGGRR-like: byte 0 red, byte 1 green, byte 2 blue, byte 3 flags.
inline constexpr uint32_t kTexelOpaque = 1u << 24;
inline constexpr uint32_t kTexelFullbright = 2u << 24;  // not darkened by distance (flames)

// Transparent texels after the last row, so that vector loads may run past a row's end.
inline constexpr int kSpritePadding = 32;

struct SpriteImage {
  int width = 0, height = 0;      // texels; row 0 is the top of the object
  std::vector<uint32_t> texels;   // height x width, row-major, then kSpritePadding zeros
};

struct Sprite {
  double width = 0, height = 0;   // world units: the catalog's extents, the bitmap's bounds
  double texels_per_unit = 0;     // of level 0; level l has texels_per_unit / 2^l
  std::vector<SpriteImage> levels;
};

// The drawn colour of a colour word: strongly saturated, far from the grey walls and floor.
std::array<uint8_t, 3> object_rgb(Colour c);

// The sprite of one object at `texels_per_unit` (level 0), down to a few texels. Cached
// process-wide by (type, colour, extents, resolution): built once, shared by renderers.
std::shared_ptr<const Sprite> sprite_of(const ObjectKind& kind, double texels_per_unit = 4);

}  // namespace raygate
