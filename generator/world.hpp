#pragma once
// The game rules: actions, walls, reaching objects, the step limit. The renderer only draws
// a const world; nothing here knows about pixels.
#include <cstdint>

#include "generator/config.hpp"
#include "generator/episode.hpp"

namespace raygate {

enum class Action : uint8_t { TurnLeft = 0, TurnRight = 1, Forward = 2 };
inline constexpr int kNumActions = 3;
const char* to_string(Action a);

enum class Outcome : uint8_t { Running = 0, Success = 1, WrongObject = 2, Timeout = 3 };
const char* to_string(Outcome o);

struct AgentState {
  Pose pose;
  int steps = 0;  // actions taken so far
  Outcome outcome = Outcome::Running;
  int reached_slot = -1;  // the object slot reached, if any

  bool done() const { return outcome != Outcome::Running; }
};

AgentState initial_state(const Episode& episode);

// Applies one action: turns change the heading by config.turn_degrees; forward moves
// config.step_length, sliding along walls (the agent keeps agent_radius from them). An
// object within reach_radius ends the episode (success if it is the target); otherwise the
// episode times out after max_steps actions. A finished episode is left unchanged.
void step(const EnvConfig& config, const Episode& episode, AgentState& state, Action action);

// The pose after `action` from `pose` (walls applied), without ending anything.
Pose next_pose(const EnvConfig& config, const Pose& pose, Action action);

// The slot of the nearest object within reach_radius of (x, y), or -1.
int reached_object(const EnvConfig& config, const Episode& episode, double x, double y);

// Angle in (-pi, pi].
double wrap_angle(double a);

}  // namespace raygate
