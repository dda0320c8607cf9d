#pragma once
// The environment spec: one plain struct with documented defaults, validated in one place
// and serialised (as JSON) into every file produced with it.
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace raygate {

struct EnvConfig {
  // Room and rules (docs/world.md, "The task's facts" and "Rules").
  double room_size = 384;     // square room, world units
  double agent_radius = 16;   // walls stop the agent this far from them
  double reach_radius = 40;   // an object is reached within this distance
  // The labeller's, not the world's: how far beyond reach_radius the oracle's aim keeps from
  // wrong objects (oracle/oracle.cpp). At 8 a step taken with the heading up to half a turn
  // off the aim still ends outside their reach; wider leaves a learner room (docs/world.md).
  // Written to JSON only when not 8, so files made before it existed still compare equal.
  double oracle_margin = 8;
  int max_steps = 30;         // T: the episode times out after this many actions
  // Actions: chosen so the oracle finishes >= 99% of hard episodes within T (docs/world.md).
  double turn_degrees = 25;   // turn left / turn right
  double step_length = 30;    // move forward
  // Camera.
  double fov_degrees = 106;   // horizontal field of view (ZDoom's at a 16:9 screen)
  int width = 300;            // frame size fed to the network
  int height = 168;
  double eye_height = 41;     // Doom's player view height
  double wall_height = 128;

  // Throws std::invalid_argument naming the first bad field.
  void validate() const;
  nlohmann::json to_json() const;
  // Unknown keys are an error; missing keys keep their defaults. Validates.
  static EnvConfig from_json(const nlohmann::json& j);
};

}  // namespace raygate
