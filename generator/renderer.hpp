#pragma once
// The first-person raycaster: draws a const world (episode + agent pose) into an RGB frame.
// It never changes the world; game rules live in world.hpp.
#include <cstdint>
#include <memory>

#include "generator/catalog.hpp"
#include "generator/config.hpp"
#include "generator/episode.hpp"

namespace raygate {

struct RenderKernels;  // generator/render_kernels.hpp

class Renderer {
 public:
  // Draws with render_kernels(): the fastest kernel set this CPU runs.
  explicit Renderer(const EnvConfig& config, const Catalog& catalog = Catalog::standard());
  // Draws with the given kernel set (tests and benchmarks compare them).
  Renderer(const EnvConfig& config, const RenderKernels& kernels, const Catalog& catalog = Catalog::standard());
  ~Renderer();
  Renderer(Renderer&&) noexcept;

  // Draws the view from `pose` into rgb (config.height x config.width x 3, row-major HWC).
  // Thread-safe: concurrent calls on one Renderer are allowed.
  void render(const Episode& episode, const Pose& pose, uint8_t* rgb) const;

  int width() const;
  int height() const;
  size_t frame_bytes() const { return static_cast<size_t>(width()) * height() * 3; }
  const RenderKernels& kernels() const;  // the set it draws with

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace raygate
