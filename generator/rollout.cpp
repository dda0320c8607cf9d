#include "generator/rollout.hpp"

#include <omp.h>

#include <algorithm>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <optional>
#include <stdexcept>

#include "base/mpi_job.hpp"
#include "generator/renderer.hpp"

namespace raygate {
namespace {

// Batches a thread may run ahead of the delivered ones, per thread: more than one evens
// out batches of unequal length without holding many frames.
constexpr size_t kBatchesPerThread = 2;

struct Run {
  const EnvConfig& config;
  const EpisodeSource& source;
  const RolloutPolicies& policies;
  const RolloutOptions& options;
  const Renderer* renderer;  // null when no frame is needed
  bool record_steps;
};

// Steps episodes [begin, end) in lockstep to their end, into traces[0 .. end-begin).
// `render_threads` > 1 renders the batch's frames in parallel (InsidePolicy).
void run_batch(const Run& run, size_t begin, size_t end, EpisodeTrace* traces, int render_threads) {
  const size_t n = end - begin;
  const int max_steps = run.config.max_steps;
  const size_t frame_bytes = run.renderer ? run.renderer->frame_bytes() : 0;
  const bool compress = run.options.record_frames && run.options.compress_frames;
  const bool record_raw = run.options.record_frames && !compress;
  // Frames not kept raw: one per episode of the batch, reused across batches of a thread
  // (fresh pages would cost a page fault per 4 KiB).
  thread_local std::vector<uint8_t> scratch_frames;
  uint8_t* scratch = nullptr;
  if (run.renderer && !record_raw) {
    if (scratch_frames.size() < n * frame_bytes) scratch_frames.resize(n * frame_bytes);
    scratch = scratch_frames.data();
  }

  for (size_t i = 0; i < n; ++i) {
    EpisodeTrace& t = traces[i];
    t.index = begin + i;
    t.episode = run.source(begin + i);
    t.final_state = initial_state(t.episode);
    if (run.record_steps) t.steps.reserve(max_steps);
    if (compress) t.compressed.reserve(max_steps);
    if (record_raw) {
      t.frame_bytes = frame_bytes;
      t.frames.reset(new uint8_t[static_cast<size_t>(max_steps) * frame_bytes]);  // untouched pages cost nothing
    }
  }

  std::vector<size_t> live(n);
  for (size_t i = 0; i < n; ++i) live[i] = i;
  std::vector<Observation> batch;
  std::vector<Action> labels, actions;
  Policy* acting = run.policies.acting;
  Policy* labeller = run.policies.labeller;
  while (!live.empty()) {
    const size_t m = live.size();
    batch.resize(m);
    for (size_t k = 0; k < m; ++k) {
      EpisodeTrace& t = traces[live[k]];
      uint8_t* frame = nullptr;
      if (run.renderer)
        frame = record_raw ? t.frames.get() + static_cast<size_t>(t.final_state.steps) * frame_bytes
                              : scratch + live[k] * frame_bytes;
      batch[k] = {&t.episode, &t.final_state, frame};
    }
    if (run.renderer) {
      if (compress)
        for (size_t k = 0; k < m; ++k) traces[live[k]].compressed.emplace_back();
#pragma omp parallel for schedule(dynamic, 4) num_threads(render_threads) if (render_threads > 1)
      for (size_t k = 0; k < m; ++k) {
        uint8_t* frame = const_cast<uint8_t*>(batch[k].frame);
        run.renderer->render(*batch[k].episode, batch[k].state->pose, frame);
        if (compress)
          traces[live[k]].compressed.back() = dataset::compress_frame(frame, run.config.height, run.config.width);
      }
    }
    if (labeller) {
      labeller->act(batch, labels);
      if (labels.size() != m) throw std::runtime_error("policy " + labeller->name() + " returned a wrong number of actions");
    }
    if (acting == labeller) {
      actions = labels;
    } else {
      acting->act(batch, actions);
      if (actions.size() != m) throw std::runtime_error("policy " + acting->name() + " returned a wrong number of actions");
    }
    size_t still = 0;
    for (size_t k = 0; k < m; ++k) {
      EpisodeTrace& t = traces[live[k]];
      if (run.record_steps) {
        StepTrace s;
        s.pose = t.final_state.pose;
        s.action = actions[k];
        s.label = labeller ? labels[k] : actions[k];
        if (run.policies.actor_of) s.actor = run.policies.actor_of(t.episode, t.final_state.steps);
        else s.actor = acting == labeller ? dataset::Actor::Oracle : dataset::Actor::Learner;
        t.steps.push_back(s);
      }
      step(run.config, t.episode, t.final_state, actions[k]);
      if (!t.final_state.done()) live[still++] = live[k];
    }
    live.resize(still);
  }
}

}  // namespace

int resolve_threads(int threads) {
  if (threads < 0) throw std::invalid_argument("threads must be >= 0 (0 = all cores), got " + std::to_string(threads));
  return threads == 0 ? mpi::cores_per_rank(omp_get_max_threads()) : threads;
}

std::vector<EpisodeResult> run_rollouts(const EnvConfig& config, size_t count, const EpisodeSource& source,
                                        const RolloutPolicies& policies, const RolloutOptions& options,
                                        RolloutSink* sink, const RolloutProgress& progress) {
  if (!policies.acting) throw std::invalid_argument("rollouts need an acting policy");
  if (options.batch_size < 1) throw std::invalid_argument("batch size must be positive");
  const int threads = resolve_threads(options.threads);
  const bool need_frames = options.record_frames || policies.acting->needs_frames() ||
                           (policies.labeller && policies.labeller->needs_frames());
  std::optional<Renderer> renderer;
  if (need_frames) renderer.emplace(config);
  const Run run{config, source, policies, options, renderer ? &*renderer : nullptr,
                options.record_steps || options.record_frames};

  const size_t batch = static_cast<size_t>(options.batch_size);
  const size_t batches = (count + batch - 1) / batch;
  std::vector<EpisodeResult> results(count);
  size_t states = 0;
  // Hands a finished batch to the sink, in order (callers serialise this).
  auto deliver = [&](std::vector<EpisodeTrace>& traces) {
    size_t last = 0;
    for (EpisodeTrace& t : traces) {
      results[t.index] = {t.final_state.outcome, t.final_state.steps, t.final_state.reached_slot};
      states += static_cast<size_t>(t.final_state.steps);
      last = t.index + 1;
      if (sink) sink->consume(std::move(t));
    }
    traces.clear();
    traces.shrink_to_fit();
    if (progress) progress(last, states);
  };

  if (options.parallelism == RolloutParallelism::InsidePolicy) {
    std::vector<EpisodeTrace> traces;
    for (size_t b = 0; b < batches; ++b) {
      const size_t begin = b * batch, end = std::min(count, begin + batch);
      traces.resize(end - begin);
      run_batch(run, begin, end, traces.data(), threads);
      deliver(traces);
    }
    return results;
  }

  // Batches: threads take batches in order; a finished batch waits until every earlier one
  // is delivered, and the thread that completes the lowest undelivered batch delivers it and
  // the ready ones after it while the other threads keep rolling out (writing overlaps
  // rendering). No thread starts a batch more than `window` ahead of delivery, which bounds
  // the frames held.
  const size_t window = static_cast<size_t>(threads) * kBatchesPerThread;
  std::vector<std::vector<EpisodeTrace>> finished(batches);
  std::vector<char> ready(batches, 0);
  size_t next = 0, delivered = 0;
  bool delivering = false, failed = false;
  std::exception_ptr failure;
  std::mutex mutex;
  std::condition_variable moved_on;
  auto fail = [&](std::unique_lock<std::mutex>&) {
    if (!failure) failure = std::current_exception();
    failed = true;
    moved_on.notify_all();
  };
#pragma omp parallel num_threads(threads)
  {
    std::unique_lock<std::mutex> lock(mutex);
    while (!failed && next < batches) {
      const size_t b = next++;
      moved_on.wait(lock, [&] { return failed || b < delivered + window; });
      if (failed) break;
      lock.unlock();
      std::vector<EpisodeTrace> traces(std::min(count, (b + 1) * batch) - b * batch);
      try {
        run_batch(run, b * batch, b * batch + traces.size(), traces.data(), 1);
      } catch (...) {
        lock.lock();
        fail(lock);
        break;
      }
      lock.lock();
      finished[b] = std::move(traces);
      ready[b] = 1;
      if (delivering) continue;  // the delivering thread will pick it up
      delivering = true;
      while (!failed && delivered < batches && ready[delivered]) {
        std::vector<EpisodeTrace> out = std::move(finished[delivered]);
        lock.unlock();
        try {
          deliver(out);
        } catch (...) {
          lock.lock();
          fail(lock);
          break;
        }
        lock.lock();
        ++delivered;
        moved_on.notify_all();
      }
      delivering = false;
    }
  }
  if (failure) std::rethrow_exception(failure);
  return results;
}

}  // namespace raygate
