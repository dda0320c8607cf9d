#pragma once
// The look of the room's surfaces: wall bricks, floor tiles and ceiling panels, and the
// light that dims with distance. Colours are low-saturation greys and browns so that the
// strongly coloured objects stand out. The renderer turns these into small palettes that
// it indexes per pixel with bit masks (power-of-two tile sizes).
#include <array>
#include <cstdint>

namespace raygate::textures {

// Packed colour as the renderer holds it: byte 0 red, 1 green, 2 blue.
inline constexpr uint32_t rgb(int r, int g, int b) {
  return static_cast<uint32_t>(r) | static_cast<uint32_t>(g) << 8 | static_cast<uint32_t>(b) << 16;
}

// Bricks: courses kBrickHeight tall, bricks kBrickWidth long, every other course offset by
// half a brick; mortar lines kMortar units wide (at least a pixel at any distance).
inline constexpr int kBrickHeightLog2 = 4;  // 16 units
inline constexpr int kBrickWidth = 32;
inline constexpr double kMortar = 1.5;
// Flats: square tiles of 2^shift units with grout lines.
inline constexpr int kFloorTileLog2 = 5;    // 32 units
inline constexpr int kCeilingTileLog2 = 6;  // 64 units
inline constexpr double kGrout = 1.25;

// Light in (0, 1]: 1 near the eye, falling smoothly with distance (Doom's diminishing light).
double light(double distance);

// Wall palettes, quantised by light level: entries 0..3 are brick tints, 4 is mortar.
// Side 0 = the walls x = 0 and x = room (west/east), side 1 = y = 0 and y = room (darker,
// as in Wolfenstein, so corners read clearly).
inline constexpr int kLightLevels = 64;
inline constexpr int kWallEntries = 5;
int light_level(double light);  // 0 .. kLightLevels-1
uint32_t wall_colour(int side, int level, int entry);

// A flat's 16-entry palette for one screen row: entries 0..7 are tile tints, 8..15 grout.
// `fade` in [0, 1] blends the pattern to its mean colour where it is too fine to show.
std::array<uint32_t, 16> floor_palette(double light, double fade);
std::array<uint32_t, 16> ceiling_palette(double light, double fade);

}  // namespace raygate::textures
