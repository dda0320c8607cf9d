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
// Steps 1 and 3 are the kernels of one kernel set (render_kernels.hpp); this file sets up
// their tables and per-row inputs and places the sprites.
#include "generator/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

#include "generator/render_kernels.hpp"
#include "generator/sprites.hpp"
#include "generator/textures.hpp"

namespace raygate {
namespace {

using render::kFlatFrac;
using render::kLanes;
using render::kLevelSteps;

constexpr double kPi = 3.14159265358979323846;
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

render::ColumnArrays column_arrays(const Scratch& f) {
  return {f.depth.get(),
          f.top.get(),
          f.bottom.get(),
          f.v0.get(),
          f.dv.get(),
          f.mortar_threshold.get(),
          {f.course[0].get(), f.course[1].get(), f.course[2].get(), f.course[3].get()},
          f.mortar.get()};
}

render::WallColumns wall_columns(const Scratch& f) {
  return {f.top.get(),       f.bottom.get(),    f.v0.get(),        f.dv.get(),        f.mortar_threshold.get(),
          f.course[0].get(), f.course[1].get(), f.course[2].get(), f.course[3].get(), f.mortar.get()};
}

Scratch& scratch(int wp) {
  thread_local Scratch s;
  s.reserve(wp);
  return s;
}

// A sprite as placed in this frame.
struct SpriteDraw {
  double depth = 0;
  int slot = 0;
  int y0 = 0, y1 = 0;  // screen rows, clipped
  double top = 0, rows_per_texel_inv = 0;
  const SpriteImage* image = nullptr;
  render::SpriteRow columns;  // what the sprite row kernel reads
};

}  // namespace

struct Renderer::Impl {
  EnvConfig config;
  int W = 0, H = 0, Wp = 0;
  double focal = 0, centre_y = 0;
  const RenderKernels* kernels = nullptr;
  std::vector<double> column_offset;  // (x + 0.5 - W/2) / focal: the ray's sideways slope
  // Per row: the flat's distance along the view direction, its palette and grout width.
  std::vector<double> row_distance;
  std::vector<uint8_t> row_is_floor;
  Aligned<uint32_t> row_palette;  // H x 16
  std::vector<uint32_t> row_grout;
  std::vector<uint32_t> wall_table;  // [side][level][entry]
  std::vector<uint8_t> level_at;     // light level by distance, in steps of 1/kLevelSteps
  std::vector<int32_t> level_at32;   // the same, as gather wants it
  double inv_focal = 0;
  render::ColumnTables column_tables{};  // the above as the column kernels read them
  std::vector<std::shared_ptr<const Sprite>> sprites;  // by object id

  Impl(const EnvConfig& c, const Catalog& catalog, const RenderKernels& k) : config(c), kernels(&k) {
    config.validate();
    W = c.width;
    H = c.height;
    Wp = padded(W);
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
      row_grout[y] = static_cast<uint32_t>(render::fixed(grout, kFlatFrac));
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
    column_tables = {W,
                     H,
                     Wp,
                     focal,
                     inv_focal,
                     centre_y,
                     c.room_size,
                     c.wall_height,
                     c.eye_height,
                     column_offset.data(),
                     wall_table.data(),
                     level_at.data(),
                     level_at32.data(),
                     static_cast<int>(level_at.size())};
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
      render::SpriteRow& s = d.columns;
      s.x0 = static_cast<int>(std::clamp(std::ceil(left - 0.5), 0.0, double(W)));
      s.x1 = static_cast<int>(std::clamp(std::ceil(right - 0.5), 0.0, double(W)));
      d.y0 = static_cast<int>(std::clamp(std::ceil(top - 0.5), 0.0, double(H)));
      d.y1 = static_cast<int>(std::clamp(std::ceil(bottom - 0.5), 0.0, double(H)));
      if (s.x0 >= s.x1 || d.y0 >= d.y1) continue;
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
      s.shade = static_cast<uint32_t>(std::lround(256 * std::min(1.0, 0.4 + 0.7 * l)));
      int32_t* cm = f.colmap[n].get();
      uint16_t* vis = f.visible[n].get();
      const double cols = d.image->width / (right - left);
      std::fill(vis, vis + (s.x1 - s.x0 + kLanes - 1) / kLanes, 0);
      for (int x = s.x0; x < s.x1; ++x) {
        cm[x] = std::clamp(static_cast<int>(std::floor((x + 0.5 - left) * cols)), 0, d.image->width - 1);
        const int k = x - s.x0;
        if (depth < f.depth[x]) vis[k / kLanes] |= static_cast<uint16_t>(1u << (k % kLanes));
      }
      // Vector loads of a 16-column block may run past x1: keep those lanes in range.
      for (int x = s.x1; x < s.x1 + kLanes; ++x) cm[x] = cm[s.x1 - 1];
      s.colmap = cm;
      s.visible = vis;
      s.narrow = cols < 2;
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
    const double dir_x = std::cos(pose.heading), dir_y = std::sin(pose.heading);
    const RenderKernels& k = *kernels;
    k.columns(column_tables, {pose.x, pose.y, dir_x, dir_y}, column_arrays(f));
    SpriteDraw draws[kObjectsPerEpisode];
    const int n = place_sprites(e, pose, f, draws);

    const double right_x = dir_y, right_y = -dir_x;
    const double first = column_offset[0];  // the slope at column 0
    const auto flat_row = [&](int y) {
      const double d = row_distance[y];
      render::FlatRow r;
      r.ix0 = static_cast<uint32_t>(render::fixed(pose.x + d * (dir_x + right_x * first), kFlatFrac));
      r.iy0 = static_cast<uint32_t>(render::fixed(pose.y + d * (dir_y + right_y * first), kFlatFrac));
      r.bx = static_cast<uint32_t>(render::fixed(d * right_x * inv_focal, kFlatFrac));
      r.by = static_cast<uint32_t>(render::fixed(d * right_y * inv_focal, kFlatFrac));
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
        k.sprite_row(s.columns, src, row);
      }
      k.pack_row(row, W, rgb + static_cast<size_t>(y) * W * 3);
    };
    uint32_t* row = f.row.get();
    const render::WallColumns walls = wall_columns(f);
    for (int y = 0; y < H; ++y) {
      const render::FlatRow r = flat_row(y);
      k.background_row(walls, r, Wp, y, row);
      finish_row(y, row);
    }
  }
};

Renderer::Renderer(const EnvConfig& config, const Catalog& catalog) : Renderer(config, render_kernels(), catalog) {}
Renderer::Renderer(const EnvConfig& config, const RenderKernels& kernels, const Catalog& catalog)
    : impl_(std::make_unique<Impl>(config, catalog, kernels)) {}
Renderer::~Renderer() = default;
Renderer::Renderer(Renderer&&) noexcept = default;

void Renderer::render(const Episode& episode, const Pose& pose, uint8_t* rgb) const { impl_->render(episode, pose, rgb); }
int Renderer::width() const { return impl_->W; }
int Renderer::height() const { return impl_->H; }
const RenderKernels& Renderer::kernels() const { return *impl_->kernels; }

}  // namespace raygate
