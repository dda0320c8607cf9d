#include "generator/textures.hpp"

#include <algorithm>
#include <cmath>

namespace raygate::textures {
namespace {

struct Colour3 {
  double r, g, b;
};

uint32_t shaded(Colour3 c, double k) {
  auto byte = [&](double v) { return static_cast<int>(std::lround(std::clamp(v * k, 0.0, 255.0))); };
  return rgb(byte(c.r), byte(c.g), byte(c.b));
}

// Stone bricks in warm grey; mortar darker.
constexpr Colour3 kBricks[4] = {{134, 126, 114}, {122, 116, 106}, {144, 136, 122}, {114, 108, 100}};
constexpr Colour3 kMortarColour = {74, 70, 64};
constexpr double kSideLight[2] = {1.0, 0.8};

// Floor: dark slate tiles in eight close tints; ceiling: cooler grey panels.
constexpr Colour3 kFloorTiles[8] = {{96, 90, 80}, {88, 83, 74}, {102, 96, 86}, {84, 79, 71},
                                    {92, 87, 78}, {99, 93, 83}, {86, 81, 72}, {94, 88, 79}};
constexpr Colour3 kFloorGrout = {56, 53, 48};
constexpr Colour3 kCeilingPanels[8] = {{78, 80, 86}, {72, 74, 80}, {82, 84, 90}, {70, 72, 78},
                                       {76, 78, 84}, {80, 82, 88}, {74, 76, 82}, {84, 86, 92}};
constexpr Colour3 kCeilingGrout = {48, 50, 54};

std::array<uint32_t, 16> flat_palette(const Colour3 (&tiles)[8], Colour3 grout, double light, double fade) {
  Colour3 mean{0, 0, 0};
  for (const auto& t : tiles) mean = {mean.r + t.r / 8, mean.g + t.g / 8, mean.b + t.b / 8};
  // The mean of what a coarse pixel covers: mostly tile, a little grout.
  mean = {0.9 * mean.r + 0.1 * grout.r, 0.9 * mean.g + 0.1 * grout.g, 0.9 * mean.b + 0.1 * grout.b};
  auto blend = [&](Colour3 c) {
    return Colour3{c.r + (mean.r - c.r) * fade, c.g + (mean.g - c.g) * fade, c.b + (mean.b - c.b) * fade};
  };
  std::array<uint32_t, 16> p{};
  for (int i = 0; i < 8; ++i) p[i] = shaded(blend(tiles[i]), light);
  for (int i = 8; i < 16; ++i) p[i] = shaded(blend(grout), light);
  return p;
}

}  // namespace

double light(double distance) {
  const double d = std::max(0.0, distance) / 600.0;
  return 1.0 / (1.0 + d * std::sqrt(d));
}

int light_level(double l) { return std::clamp(static_cast<int>(l * (kLightLevels - 1) + 0.5), 0, kLightLevels - 1); }

uint32_t wall_colour(int side, int level, int entry) {
  const double k = kSideLight[side] * level / (kLightLevels - 1.0);
  return shaded(entry < 4 ? kBricks[entry] : kMortarColour, k);
}

std::array<uint32_t, 16> floor_palette(double light, double fade) {
  return flat_palette(kFloorTiles, kFloorGrout, light, fade);
}

std::array<uint32_t, 16> ceiling_palette(double light, double fade) {
  return flat_palette(kCeilingPanels, kCeilingGrout, light, fade);
}

}  // namespace raygate::textures
