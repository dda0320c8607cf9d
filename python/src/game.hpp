#pragma once
// One episode being played for Python: the world's own rules, renderer and oracle (nothing
// reimplemented), plus the paper's rewards. Env holds one Game, VecEnv many; a Game is not
// thread-safe, distinct Games over one GameWorld are.
#include <cstdint>
#include <string>
#include <vector>

#include "generator/config.hpp"
#include "generator/episode.hpp"
#include "generator/renderer.hpp"
#include "generator/world.hpp"
#include "oracle/oracle.hpp"

namespace raygate::python {

// What every game of an Env or VecEnv shares: settings, the renderer and the oracle.
struct GameWorld {
  GameWorld(const EnvConfig& config, Mode mode, Split split, OracleVariant oracle);
  EnvConfig config;
  Mode mode;
  Split split;
  Renderer renderer;
  Oracle oracle;
};

// The paper's rewards (Chaplot et al. 2018): +1 at the target, -0.2 at a wrong object,
// 0 otherwise (a timeout included).
float reward_of(Outcome outcome);

class Game {
 public:
  explicit Game(const GameWorld& world) : world_(&world) {}

  // A new episode on the map of this episode seed (generator/seeds.hpp).
  void reset(uint64_t episode_seed);
  // Applies the action and returns its reward; throws when no episode is running.
  float step(Action action);
  // The current view, config.height x config.width x 3 RGB.
  void draw(uint8_t* rgb) const;
  Action oracle_action() const { return world_->oracle.action(episode_, state_); }
  // Gymnasium's endings: terminated at an object (the target or a wrong one), truncated by
  // the step limit.
  bool terminated() const {
    return state_.outcome == Outcome::Success || state_.outcome == Outcome::WrongObject;
  }
  bool truncated() const { return state_.outcome == Outcome::Timeout; }

  bool started() const { return started_; }
  const Episode& episode() const { return episode_; }
  const AgentState& state() const { return state_; }
  const std::vector<Pose>& trajectory() const { return trajectory_; }
  const GameWorld& world() const { return *world_; }

 private:
  const GameWorld* world_;
  bool started_ = false;
  Episode episode_;
  AgentState state_;
  std::vector<Pose> trajectory_;
};

// Action from a Python integer; throws std::invalid_argument naming the three actions.
Action action_from_int(long long a);

}  // namespace raygate::python
