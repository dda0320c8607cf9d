#include "generator/world.hpp"

#include <algorithm>
#include <cmath>

namespace raygate {
namespace {
constexpr double kPi = 3.14159265358979323846;
}

const char* to_string(Action a) {
  switch (a) {
    case Action::TurnLeft: return "turn_left";
    case Action::TurnRight: return "turn_right";
    case Action::Forward: return "forward";
  }
  return "?";
}

const char* to_string(Outcome o) {
  switch (o) {
    case Outcome::Running: return "running";
    case Outcome::Success: return "success";
    case Outcome::WrongObject: return "wrong_object";
    case Outcome::Timeout: return "timeout";
  }
  return "?";
}

double wrap_angle(double a) {
  a = std::remainder(a, 2 * kPi);  // [-pi, pi]
  return a <= -kPi ? a + 2 * kPi : a;
}

AgentState initial_state(const Episode& episode) {
  AgentState s;
  s.pose = episode.start;
  return s;
}

Pose next_pose(const EnvConfig& config, const Pose& pose, Action action) {
  Pose p = pose;
  const double turn = config.turn_degrees * kPi / 180;
  switch (action) {
    case Action::TurnLeft: p.heading = wrap_angle(p.heading + turn); break;
    case Action::TurnRight: p.heading = wrap_angle(p.heading - turn); break;
    case Action::Forward: {
      const double lo = config.agent_radius, hi = config.room_size - config.agent_radius;
      p.x = std::clamp(p.x + config.step_length * std::cos(p.heading), lo, hi);
      p.y = std::clamp(p.y + config.step_length * std::sin(p.heading), lo, hi);
      break;
    }
  }
  return p;
}

int reached_object(const EnvConfig& config, const Episode& episode, double x, double y) {
  int best = -1;
  double best_dist = config.reach_radius;
  for (int i = 0; i < kObjectsPerEpisode; ++i) {
    const double d = std::hypot(episode.objects[i].x - x, episode.objects[i].y - y);
    if (d <= best_dist) {
      best = i;
      best_dist = d;
    }
  }
  return best;
}

void step(const EnvConfig& config, const Episode& episode, AgentState& state, Action action) {
  if (state.done()) return;
  state.pose = next_pose(config, state.pose, action);
  ++state.steps;
  const int reached = reached_object(config, episode, state.pose.x, state.pose.y);
  if (reached >= 0) {
    state.reached_slot = reached;
    state.outcome = reached == episode.target_slot ? Outcome::Success : Outcome::WrongObject;
  } else if (state.steps >= config.max_steps) {
    state.outcome = Outcome::Timeout;
  }
}

}  // namespace raygate
