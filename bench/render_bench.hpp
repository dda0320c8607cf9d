#pragma once
// Speed of the raycaster on one core, beside the memory-write limit measured in the same
// run: a bare memset of the same frame buffer. Render and memset batches alternate, so both
// see the same machine (other processes, clock changes) and their ratio stays meaningful
// on a busy machine.
#include <cstdint>
#include <string>

namespace raygate::bench {

struct RenderBenchOptions {
  int width = 300, height = 168;
  long frames = 0;          // frames to render (and memsets to run); 0: run for `seconds`
  double seconds = 3.0;     // timed wall time per measurement when frames == 0
  int threads = 1;          // > 1 also measures all threads rendering at once
  int poses = 1024;         // distinct (episode, pose) pairs cycled through
  uint64_t seed = 1;
};

// Rates are per second of the measuring thread's CPU time (CLOCK_THREAD_CPUTIME_ID): what
// one core does, whether or not other processes share it. Wall-clock rates sit beside; on
// an idle machine the two agree.
struct RenderBenchReport {
  RenderBenchOptions options;
  long frames = 0;                          // single-thread frames rendered
  double seconds = 0;                       // their CPU time
  double frames_per_second = 0;             // single thread, per CPU second, whole run
  double memset_frames_per_second = 0;      // memset of the frame buffer, same run
  double ratio_to_memset = 0;
  double wall_frames_per_second = 0;        // the same per wall-clock second
  double wall_memset_frames_per_second = 0;
  double best_batch_frames_per_second = 0;  // fastest batch by wall clock (least disturbed)
  double best_batch_memset_frames_per_second = 0;
  size_t frame_bytes = 0;
  std::string kernels;                      // the renderer's kernel set (RAYGATE_RENDER_KERNELS forces one)
  int threads = 1;
  double threaded_frames_per_second = 0;    // all threads together, per wall second (threads > 1)
};

RenderBenchReport run_render_bench(const RenderBenchOptions& options);

std::string to_json(const RenderBenchReport& report);
std::string to_text(const RenderBenchReport& report);

}  // namespace raygate::bench
