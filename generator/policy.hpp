#pragma once
// What acts in the world: the oracle (true state), the learned network (frames and
// instruction), or a mixture of both. Policies see batches: many episodes in lockstep.
#include <cstdint>
#include <string>
#include <vector>

#include "generator/episode.hpp"
#include "generator/world.hpp"

namespace raygate {

struct Observation {
  const Episode* episode = nullptr;
  const AgentState* state = nullptr;
  const uint8_t* frame = nullptr;  // RGB, height x width x 3, row-major; null if not rendered
};

class Policy {
 public:
  virtual ~Policy() = default;
  // One action per observation. Must be deterministic for the same observations.
  virtual void act(const std::vector<Observation>& batch, std::vector<Action>& actions) = 0;
  // False when the policy reads true state only, so frames need not be rendered for it.
  virtual bool needs_frames() const { return true; }
  // True when the policy remembers earlier steps of an episode (a recurrent network): then
  // every act() call must hold every running episode, each step in order from its first.
  virtual bool has_memory() const { return false; }
  virtual std::string name() const = 0;
};

}  // namespace raygate
