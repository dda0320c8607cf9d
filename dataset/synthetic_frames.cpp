#include "dataset/synthetic_frames.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace raygate::dataset {
namespace {

constexpr int kTexture = 64;
constexpr double kRoom = 384;

// A brick texture with per-texel noise (what makes wall pixels hard to compress).
const uint8_t* brick_texel(int u, int v) {
  static const auto* texture = [] {
    static uint8_t t[kTexture][kTexture][3];
    for (int y = 0; y < kTexture; ++y)
      for (int x = 0; x < kTexture; ++x) {
        const bool mortar = y % 16 == 0 || (x + (y / 16) * 8) % 32 == 0;
        uint32_t h = uint32_t(x) * 73856093u ^ uint32_t(y) * 19349663u;
        h = (h ^ (h >> 13)) * 0x5bd1e995u;
        const int n = int(h >> 24) % 24;
        t[y][x][0] = uint8_t(mortar ? 120 : 150 + n);
        t[y][x][1] = uint8_t(mortar ? 120 : 60 + n / 2);
        t[y][x][2] = uint8_t(mortar ? 110 : 40 + n / 3);
      }
    return &t;
  }();
  return (*texture)[v & (kTexture - 1)][u & (kTexture - 1)];
}

}  // namespace

void synthetic_frame(uint8_t* rgb, int H, int W, uint64_t view) {
  const double heading = double(view % 628) * 0.01;
  const double px = 96 + double(view % 97) * 2, py = 96 + double((view / 97) % 89) * 2;
  const double focal = W / 2 / std::tan(53 * M_PI / 180);
  for (int x = 0; x < W; ++x) {
    const double a = heading + std::atan((x - W / 2 + 0.5) / focal);
    const double c = std::cos(a), s = std::sin(a);
    const double tx = c > 1e-9 ? (kRoom - px) / c : c < -1e-9 ? -px / c : 1e9;
    const double ty = s > 1e-9 ? (kRoom - py) / s : s < -1e-9 ? -py / s : 1e9;
    const double d = std::min(tx, ty), along = tx < ty ? py + d * s : px + d * c;
    const double perp = std::max(1.0, d * std::cos(a - heading));
    const int wall = int(128 * focal / perp);
    const int top = H / 2 - wall / 2, bottom = H / 2 + wall / 2;
    const double shade = std::max(0.3, 1 - perp / 600);
    const int u = int(along);
    for (int y = 0; y < H; ++y) {
      uint8_t* p = rgb + (size_t(y) * W + x) * 3;
      if (y < top) {
        p[0] = uint8_t(40 + y / 4), p[1] = uint8_t(40 + y / 4), p[2] = uint8_t(60 + y / 3);
      } else if (y >= bottom) {
        p[0] = uint8_t(60 + (y - bottom) / 3), p[1] = uint8_t(50 + (y - bottom) / 3), p[2] = uint8_t(40 + (y - bottom) / 4);
      } else {
        const uint8_t* t = brick_texel(u, int((y - top) * double(kTexture) / std::max(1, wall)));
        for (int ch = 0; ch < 3; ++ch) p[ch] = uint8_t(t[ch] * shade);
      }
    }
  }
  for (int o = 0; o < 5; ++o) {  // sprites: flat colours, lit from one side
    const int cx = W / 6 * (o + 1) + int((view * 3 + o * 7) % 20) - 10, cy = H / 2 + H / 16;
    const int half = W / 40 + o * 2, tall = H / 8 + o * 6;
    const uint8_t colour[3] = {uint8_t(o == 0 || o == 3 ? 200 : 30), uint8_t(o == 1 ? 200 : 40), uint8_t(o == 2 ? 200 : 50)};
    for (int y = std::max(0, cy - tall); y < std::min(H, cy); ++y)
      for (int x = std::max(0, cx - half); x < std::min(W, cx + half); ++x) {
        if (o % 2 && (x - cx) * (x - cx) * 4 > half * half * (1 + (cy - y) % 3)) continue;
        uint8_t* p = rgb + (size_t(y) * W + x) * 3;
        const double light = 0.6 + 0.4 * (x - cx + half) / (2.0 * half);
        for (int ch = 0; ch < 3; ++ch) p[ch] = uint8_t(colour[ch] * light);
      }
  }
}

}  // namespace raygate::dataset
