// Which kernel set runs: asked of the CPU once, or named by RAYGATE_RENDER_KERNELS.
#include "generator/render_kernels.hpp"

#include <cstdlib>
#include <stdexcept>

namespace raygate {
namespace {

// What each set's file is compiled for (generator/CMakeLists.txt).
bool cpu_runs(const RenderKernels& k) {
  __builtin_cpu_init();  // in case this runs before libgcc's own constructor
  if (&k == &render::avx512_kernels)
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("avx512vl");
  if (&k == &render::avx2_kernels) return __builtin_cpu_supports("avx2");
  return true;
}

const RenderKernels& choose() {
  if (const char* name = std::getenv("RAYGATE_RENDER_KERNELS"); name && *name) {
    const RenderKernels* k = nullptr;
    try {
      k = render_kernels_named(name);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("RAYGATE_RENDER_KERNELS: ") + e.what());
    }
    if (!k)
      throw std::invalid_argument(std::string("RAYGATE_RENDER_KERNELS: this CPU lacks the instructions of kernel set '") +
                                  name + "'");
    return *k;
  }
  for (const RenderKernels* k : {&render::avx512_kernels, &render::avx2_kernels})
    if (cpu_runs(*k)) return *k;
  return render::plain_kernels;
}

}  // namespace

const RenderKernels* render_kernels_named(const std::string& name) {
  for (const RenderKernels* k : {&render::plain_kernels, &render::avx2_kernels, &render::avx512_kernels})
    if (name == k->name) return cpu_runs(*k) ? k : nullptr;
  throw std::invalid_argument("unknown render kernel set '" + name + "' (plain, avx2 or avx512)");
}

const RenderKernels& render_kernels() {
  static const RenderKernels& chosen = choose();
  return chosen;
}

}  // namespace raygate
