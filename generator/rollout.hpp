#pragma once
// Rollouts: many episodes stepped in lockstep, batch by batch, so a policy sees a batch of
// observations per call rather than single frames. Each step renders the frames of the
// still-running episodes of a batch (only when the acting policy reads frames or frames are
// recorded), asks the labeller (the oracle) and the acting policy for their actions, records
// the state, then steps the world. Episodes are independent of their batch-mates, so the
// results are the same, and reach the sink in episode order, for any thread count.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "dataset/frame_codec.hpp"
#include "dataset/records.hpp"
#include "generator/policy.hpp"

namespace raygate {

// One recorded state.
struct StepTrace {
  Pose pose;                                      // before the action
  Action label = Action::Forward;                 // the labeller's action (the action taken when there is none)
  Action action = Action::Forward;                // the action taken
  dataset::Actor actor = dataset::Actor::Oracle;  // who chose it
};

// One finished episode as the sink receives it.
struct EpisodeTrace {
  size_t index = 0;  // position in the run: 0 .. count-1
  Episode episode;
  AgentState final_state;        // outcome, steps (= length), reached_slot
  std::vector<StepTrace> steps;  // one per state, in order (when recorded)
  // RGB frames of the states: steps.size() x height x width x 3, row-major HWC (when
  // recorded; uninitialised memory beyond them).
  std::unique_ptr<uint8_t[]> frames;
  size_t frame_bytes = 0;  // height * width * 3, or 0 when raw frames are not recorded
  const uint8_t* frame(size_t step) const { return frames.get() + step * frame_bytes; }
  // The frames compressed for a shard instead (RolloutOptions::compress_frames), one per state.
  std::vector<dataset::CompressedFrame> compressed;
};

struct EpisodeResult {
  Outcome outcome = Outcome::Running;
  int length = 0;  // actions taken
  int reached_slot = -1;
};

enum class RolloutParallelism {
  // Threads run whole batches at once; act() is called concurrently from several threads,
  // so the policies must be thread-safe (the oracle and the mixture of oracles are).
  Batches,
  // One batch at a time: frames are rendered in parallel, then act() is called once per step
  // from the calling thread with the whole batch, and the policy uses the threads itself
  // (batched network inference).
  InsidePolicy,
};

struct RolloutOptions {
  int batch_size = 64;  // episodes stepped in lockstep
  int threads = 0;      // 0: all cores (omp_get_max_threads())
  RolloutParallelism parallelism = RolloutParallelism::Batches;
  bool record_steps = false;   // fill EpisodeTrace::steps for the sink
  bool record_frames = false;  // fill EpisodeTrace::frames (and steps) for the sink
  // With record_frames: compress each frame for a shard (dataset::compress_frame) in the
  // thread that rendered it, while it is in cache, and fill EpisodeTrace::compressed instead.
  bool compress_frames = false;
};

struct RolloutPolicies {
  Policy* acting = nullptr;    // chooses the actions taken (required)
  Policy* labeller = nullptr;  // labels every state (the oracle); may equal acting; null: no labels
  // Who chose the action of `episode` at `step`; when empty: Oracle if acting is the
  // labeller, else Learner. Must be thread-safe.
  std::function<dataset::Actor(const Episode& episode, int step)> actor_of;
};

// Receives finished episodes in episode order, one call at a time (from one of the rollout
// threads in Batches parallelism, from the calling thread in InsidePolicy).
class RolloutSink {
 public:
  virtual ~RolloutSink() = default;
  virtual void consume(EpisodeTrace&& trace) = 0;
};

// The episode with index i of a run; called from several threads at once.
using EpisodeSource = std::function<Episode(size_t index)>;
// Called like the sink, after each delivered batch.
using RolloutProgress = std::function<void(size_t episodes_done, size_t states_done)>;

// Runs episodes 0 .. count-1 to their end; returns their results in episode order.
// At most a few batches per thread are in flight, so memory holds only their frames.
// Throws std::invalid_argument for bad options; rethrows the first exception of a policy.
std::vector<EpisodeResult> run_rollouts(const EnvConfig& config, size_t count, const EpisodeSource& source,
                                        const RolloutPolicies& policies, const RolloutOptions& options = {},
                                        RolloutSink* sink = nullptr, const RolloutProgress& progress = nullptr);

// The thread count that `threads` (0 = all cores) resolves to.
int resolve_threads(int threads);

}  // namespace raygate
