// `raygate bench render`: raycaster frames/s on one core beside a memset of the same frame
// buffer (the memory-write limit), measured in the same run.
#include <cstdio>

#include "app/command.hpp"
#include "bench/render_bench.hpp"

namespace raygate::app {
namespace {

void add_bench_render(CLI::App& root) {
  auto* cmd = bench_command(root).add_subcommand(
      "render", "Renderer frames/s on one core (single thread) vs a bare memset of the same frame buffer");
  auto o = std::make_shared<bench::RenderBenchOptions>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("--frames", o->frames, "Frames to render (and memsets to run); default: run for --seconds")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--seconds", o->seconds, "Rendering time to measure, in CPU seconds of the thread, when --frames is not given")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--threads", o->threads, "Also measure this many threads rendering at once (1: single thread only)")
      ->capture_default_str()->check(CLI::Range(1, 1024));
  cmd->add_option("--width", o->width, "Frame width")->capture_default_str()->check(CLI::Range(8, 4096));
  cmd->add_option("--height", o->height, "Frame height")->capture_default_str()->check(CLI::Range(8, 4096));
  cmd->add_option("--poses", o->poses, "Distinct episodes and poses cycled through (every mode; start and random poses)")
      ->capture_default_str()->check(CLI::Range(1, 1 << 20));
  cmd->add_option("--seed", o->seed, "Seed of the episodes and poses")->capture_default_str()->check(CLI::Range(uint64_t{0}, uint64_t{0xFFFFFFFF}));
  cmd->add_flag("--json", *json, "Print one JSON object (frames_per_second, memset_frames_per_second, ratio_to_memset, ...)");
  cmd->callback([o, json] {
    const bench::RenderBenchReport r = bench::run_render_bench(*o);
    std::fputs((*json ? bench::to_json(r) + "\n" : bench::to_text(r)).c_str(), stdout);
  });
}

}  // namespace
RAYGATE_COMMAND("bench-render", add_bench_render);
}  // namespace raygate::app
