#pragma once
// A policy that loops: it reads true state, turns left at its start heading and right
// anywhere else, so it sways between two poses until T (eval/loops.hpp, train/repeats.hpp).
#include <cmath>
#include <string>
#include <vector>

#include "generator/policy.hpp"
#include "generator/world.hpp"

namespace raygate {

class Swaying final : public Policy {
 public:
  void act(const std::vector<Observation>& batch, std::vector<Action>& actions) override {
    actions.clear();
    for (const Observation& o : batch) {
      const double start = initial_state(*o.episode).pose.heading;
      actions.push_back(std::abs(wrap_angle(o.state->pose.heading - start)) < 1e-9 ? Action::TurnLeft
                                                                                     : Action::TurnRight);
    }
  }
  bool needs_frames() const override { return false; }
  std::string name() const override { return "swaying"; }
};

}  // namespace raygate
