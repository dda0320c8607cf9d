#pragma once
// Loops: a greedy network reads only the frame and the instruction, and a frame depends only
// on the pose, so once an episode comes back to a pose it repeats the same actions until it
// times out (e.g. turn left, turn right, turn left, ... in front of its target). Counting the
// timeouts that revisited a pose tells a loop apart from a long search.
#include <cstdint>
#include <vector>

#include "generator/rollout.hpp"

namespace raygate {

// True when two states of the episode share a pose (position and heading, to 1e-6).
bool revisits_a_pose(const std::vector<StepTrace>& steps);

// Counts the timed-out episodes that revisited a pose, then hands each episode on to `next`
// (when given). Needs RolloutOptions::record_steps.
class LoopCounter : public RolloutSink {
 public:
  explicit LoopCounter(RolloutSink* next = nullptr) : next_(next) {}
  void consume(EpisodeTrace&& trace) override;
  uint64_t looped_timeouts() const { return looped_timeouts_; }

 private:
  RolloutSink* next_;
  uint64_t looped_timeouts_ = 0;
};

}  // namespace raygate
