#include "generator/sprites.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <tuple>

namespace raygate {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Rgb {
  double r = 0, g = 0, b = 0;  // 0..1
};

Rgb scaled(Rgb c, double k) { return {c.r * k, c.g * k, c.b * k}; }
Rgb mixed(Rgb a, Rgb b, double t) { return {a.r + (b.r - a.r) * t, a.g + (b.g - a.g) * t, a.b + (b.b - a.b) * t}; }
const Rgb kWhite{1, 1, 1};
const Rgb kGrey{0.35, 0.35, 0.35};

double clamp01(double v) { return std::clamp(v, 0.0, 1.0); }
double smoothstep(double a, double b, double v) {
  const double t = clamp01((v - a) / (b - a));
  return t * t * (3 - 2 * t);
}
// Brightness across a lit cylinder of half width 1 (light from the upper left).
double cylinder(double xn) { return 0.42 + 0.58 * std::pow(std::max(0.0, std::cos((xn + 0.25) * kPi / 2.5)), 0.9); }

// What the shape holds at one point: x across from the centre line, z up from the floor.
struct Sample {
  bool hit = false;
  Rgb colour;
  bool fullbright = false;
};
Sample hit(Rgb c, bool fullbright = false) { return {true, c, fullbright}; }

// Torch: a thin post on a foot, a bowl, and a large flame on top (fullbright, white core).
Sample torch(Rgb c, double w, double h, double x, double z) {
  const double flame_h = 0.36 * h, flame_base = h - flame_h;
  const double bowl_h = 0.07 * h, foot_h = 0.05 * h;
  const double post_hw = std::max(1.5, 0.13 * w);
  if (z >= flame_base) {
    const double s = (h - z) / flame_h;  // 0 at the tip, 1 at the bowl
    const double profile = std::pow(s, 0.55) * std::pow(1 - s, 0.3) / 0.535;
    const double tongues = 1 + 0.14 * std::sin(11 * s + 1.3) * (1 - s);
    const double hw = 0.5 * w * profile * tongues;
    const double xs = x - 0.06 * w * (1 - s) * std::sin(5 * s);  // a slight flicker lean
    if (std::abs(xs) > hw) return {};
    const double core = (1 - std::abs(xs) / hw) * smoothstep(0.25, 0.85, s);
    return hit(mixed(c, kWhite, 0.7 * core), true);
  }
  if (z >= flame_base - bowl_h) {
    const double t = (flame_base - z) / bowl_h;  // 0 at the rim, 1 at the bottom
    const double hw = 0.44 * w - 0.2 * w * t;
    if (std::abs(x) > hw) return {};
    return hit(scaled(mixed(c, kGrey, 0.3), 0.75 * cylinder(x / hw)));
  }
  if (z >= foot_h) {
    if (std::abs(x) > post_hw) return {};
    return hit(scaled(mixed(c, kGrey, 0.35), 0.7 * cylinder(x / post_hw)));
  }
  const double hw = 0.34 * w - 0.06 * w * (z / foot_h);
  if (std::abs(x) > hw) return {};
  return hit(scaled(mixed(c, kGrey, 0.3), 0.6 * cylinder(x / hw)));
}

// Pillar: a wide fluted column between a square base and capital.
Sample pillar(Rgb c, double w, double h, double x, double z) {
  const double base_h = 0.08 * h, cap_h = 0.09 * h, neck = 0.035 * h;
  const double hw = 0.5 * w, shaft_hw = 0.37 * w;
  const double xn = x / hw;
  if (z < base_h || z > h - cap_h) {
    const double edge = std::min(std::abs(z - (z < base_h ? base_h : h - cap_h)), z < base_h ? z : h - z);
    const double b = cylinder(xn) * (edge < 0.012 * h + 0.4 ? 0.7 : 1.0);
    return hit(scaled(c, 0.95 * b));
  }
  const bool in_neck = z < base_h + neck || z > h - cap_h - neck;
  const double half = in_neck ? 0.43 * w : shaft_hw;
  if (std::abs(x) > half) return {};
  const double xs = x / half;
  const double flutes = 0.84 + 0.16 * std::cos(xs * kPi * 4.5);
  const double b = cylinder(xs) * (in_neck ? 0.85 : flutes);
  Rgb col = scaled(c, b);
  if (b > 0.92) col = mixed(col, kWhite, 0.25 * (b - 0.92) / 0.08);
  return hit(col);
}

// Keycard: a small flat card, wider than tall, with a dark stripe and a light chip.
Sample keycard(Rgb c, double w, double h, double x, double z) {
  const double r = 0.22 * std::min(w, h);
  const double ax = std::abs(x) - (0.5 * w - r), az = std::abs(z - 0.5 * h) - (0.5 * h - r);
  if (ax > 0 && az > 0 && ax * ax + az * az > r * r) return {};  // rounded corners
  const double border = std::min({0.5 * w - std::abs(x), 0.5 * h - std::abs(z - 0.5 * h)});
  if (border < 0.9) return hit(scaled(c, 0.55));
  if (z > 0.56 * h && z < 0.76 * h) return hit(scaled(c, 0.22));  // magnetic stripe
  if (x > -0.36 * w && x < -0.08 * w && z > 0.14 * h && z < 0.42 * h) return hit(mixed(c, kWhite, 0.55));
  return hit(scaled(c, 0.95 - 0.15 * (x / w + 0.5)));
}

// Skullkey: a skull (dark eye sockets and nose) on a key shaft with two teeth.
Sample skullkey(Rgb c, double w, double h, double x, double z) {
  const double R = 0.47 * w, cz = h - R;
  const double dx = x, dz = z - cz, d2 = dx * dx + dz * dz;
  const double jaw_top = cz - 0.55 * R, jaw_bottom = cz - 1.25 * R;
  if (d2 <= R * R || (z >= jaw_bottom && z < jaw_top + 0.1 && std::abs(x) < 0.6 * R)) {
    const double ex = std::abs(x) - 0.42 * R, ez = z - (cz - 0.05 * R);
    if (ex * ex + ez * ez < 0.28 * R * 0.28 * R) return hit(scaled(c, 0.12));  // eye sockets
    if (std::abs(x) < 0.13 * R && z < cz - 0.3 * R && z > cz - 0.55 * R) return hit(scaled(c, 0.15));  // nose
    if (z < jaw_top && std::abs(std::fmod(x + 3 * R, 0.3 * R)) < 0.06 * R) return hit(scaled(c, 0.35));  // teeth gaps
    const double b = 0.55 + 0.45 * clamp01(1 - std::sqrt(std::pow(x + 0.3 * R, 2) + std::pow(z - cz - 0.35 * R, 2)) / (1.4 * R));
    return hit(mixed(scaled(c, b), kWhite, 0.18 * b));
  }
  if (z < jaw_bottom) {
    const double shaft_hw = std::max(1.2, 0.12 * w);
    if (std::abs(x) <= shaft_hw) return hit(scaled(c, 0.8 * cylinder(x / shaft_hw)));
    const double tz = z / jaw_bottom;  // 0 at the floor
    const bool tooth = (tz < 0.22 || (tz > 0.38 && tz < 0.58)) && x > 0 && x < 0.38 * w;
    if (tooth) return hit(scaled(c, 0.7));
  }
  return {};
}

// Armor: a wide chest plate with shoulders, a neck opening and a curved lower edge.
Sample armor(Rgb c, double w, double h, double x, double z) {
  const double shoulder = 0.72 * h, hwx = 0.5 * w;
  double hw;
  if (z >= shoulder) {
    const double r = 0.26 * w;  // rounded shoulder tops
    const double over = std::abs(x) - (hwx - r), up = z - (h - r);
    if (over > 0 && up > 0 && over * over + up * up > r * r) return {};
    hw = hwx;
  } else {
    hw = 0.34 * w + 0.08 * w * (z / shoulder);
  }
  if (std::abs(x) > hw) return {};
  const double neck_r = 0.2 * w;
  if (x * x + std::pow(z - h * 1.02, 2) < neck_r * neck_r) return {};
  const double xn = x / hw;
  if (z < 0.09 * h * (1 - xn * xn) + 0.02 * h) return {};  // curved lower edge
  double b = 0.5 + 0.5 * std::cos(xn * kPi / 2.2);
  if (std::abs(x) < 0.035 * w + 0.3) b = std::min(1.0, b + 0.2);               // central ridge
  if (std::abs(z - 0.34 * h) < 0.025 * h || std::abs(z - 0.55 * h) < 0.025 * h) b *= 0.6;  // plates
  if (z >= shoulder && std::abs(z - shoulder) < 0.03 * h + 0.3) b *= 0.65;  // shoulder seam
  Rgb col = scaled(c, b);
  if (b > 0.9) col = mixed(col, kWhite, 0.3 * (b - 0.9) / 0.1);
  return hit(col);
}

Sample sample(ObjectType t, Rgb c, double w, double h, double x, double z) {
  switch (t) {
    case ObjectType::Torch: return torch(c, w, h, x, z);
    case ObjectType::Pillar: return pillar(c, w, h, x, z);
    case ObjectType::Keycard: return keycard(c, w, h, x, z);
    case ObjectType::Skullkey: return skullkey(c, w, h, x, z);
    case ObjectType::Armor: return armor(c, w, h, x, z);
  }
  return {};
}

uint8_t to_byte(double v) { return static_cast<uint8_t>(std::lround(clamp01(v) * 255)); }

// One level: each texel averages a grid of samples; it is opaque when at least half of
// them hit, so the silhouette's area stays the same at every level.
SpriteImage rasterise(const ObjectKind& k, Rgb c, double tpu, int grid) {
  SpriteImage img;
  img.width = std::max(1, static_cast<int>(std::lround(k.width * tpu)));
  img.height = std::max(1, static_cast<int>(std::lround(k.height * tpu)));
  img.texels.assign(static_cast<size_t>(img.width) * img.height + kSpritePadding, 0);
  const double sx = k.width / img.width, sz = k.height / img.height;
  for (int j = 0; j < img.height; ++j)
    for (int i = 0; i < img.width; ++i) {
      Rgb sum;
      int hits = 0, bright = 0;
      for (int b = 0; b < grid; ++b)
        for (int a = 0; a < grid; ++a) {
          const double x = -0.5 * k.width + (i + (a + 0.5) / grid) * sx;
          const double z = k.height - (j + (b + 0.5) / grid) * sz;
          const Sample s = sample(k.type, c, k.width, k.height, x, z);
          if (!s.hit) continue;
          ++hits;
          bright += s.fullbright;
          sum = {sum.r + s.colour.r, sum.g + s.colour.g, sum.b + s.colour.b};
        }
      if (2 * hits < grid * grid) continue;
      const Rgb m = scaled(sum, 1.0 / hits);
      uint32_t t = to_byte(m.r) | uint32_t{to_byte(m.g)} << 8 | uint32_t{to_byte(m.b)} << 16 | kTexelOpaque;
      if (2 * bright >= hits) t |= kTexelFullbright;
      img.texels[static_cast<size_t>(j) * img.width + i] = t;
    }
  return img;
}

}  // namespace

std::array<uint8_t, 3> object_rgb(Colour c) {
  switch (c) {
    case Colour::Red: return {228, 32, 28};
    case Colour::Green: return {36, 206, 46};
    case Colour::Blue: return {40, 84, 246};
    case Colour::Yellow: return {244, 212, 30};
  }
  return {255, 255, 255};
}

std::shared_ptr<const Sprite> sprite_of(const ObjectKind& kind, double texels_per_unit) {
  using Key = std::tuple<int, int, double, double, double>;
  static std::mutex mutex;
  static std::map<Key, std::shared_ptr<const Sprite>> cache;
  const Key key{static_cast<int>(kind.type), static_cast<int>(kind.colour), kind.width, kind.height, texels_per_unit};
  std::lock_guard<std::mutex> lock(mutex);
  if (auto it = cache.find(key); it != cache.end()) return it->second;

  auto sprite = std::make_shared<Sprite>();
  sprite->width = kind.width;
  sprite->height = kind.height;
  sprite->texels_per_unit = texels_per_unit;
  const auto rgb = object_rgb(kind.colour);
  const Rgb c{rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0};
  for (int level = 0;; ++level) {
    const double tpu = texels_per_unit / (1 << level);
    if (level > 0 && std::min(kind.width, kind.height) * tpu < 2) break;
    sprite->levels.push_back(rasterise(kind, c, tpu, level == 0 ? 2 : 4));
  }
  cache.emplace(key, sprite);
  return sprite;
}

}  // namespace raygate
