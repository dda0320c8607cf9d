#pragma once
// The expert: acts from true state (episode + agent pose), never from frames. Two variants:
//   direct: the paper's rule, made safe. Aim at the target, or, when a wrong object's
//           clearance disc blocks the straight path, at the tangent of that disc; turn
//           towards the aim whenever a turn reduces the heading error (the error exceeds
//           half the turn angle), else step forward unless the step would reach a wrong
//           object. A one-step lookahead over {left, right, forward}, each followed by that
//           rule to the end of the episode, overrides the rule only where another first
//           action succeeds at least two actions sooner or the rule would fail; when every
//           first action fails, an A* search over action sequences (the world's own step)
//           finds the way.
//   scan:   the same while the target is in the field of view; while it is not, always
//           turn left. A memoryless learner that sees only the frame can imitate this: it
//           cannot know on which side an unseen target lies.
// docs/world.md states the rule exactly with its measured accuracies.
#include <optional>
#include <string>

#include "generator/policy.hpp"

namespace raygate {

enum class OracleVariant { Direct, Scan };
const char* to_string(OracleVariant v);
OracleVariant parse_oracle_variant(const std::string& s);  // "direct" | "scan"; throws otherwise

class Oracle final : public Policy {
 public:
  explicit Oracle(const EnvConfig& config, OracleVariant variant = OracleVariant::Direct,
                  const Catalog& catalog = Catalog::standard());

  // The action for one state; deterministic, thread-safe, a few microseconds.
  Action action(const Episode& episode, const AgentState& state) const;
  // The rule alone, without lookahead: what action() returns unless deviating saves at
  // least two actions or the rule would fail.
  Action rule(const Episode& episode, const AgentState& state) const;

  void act(const std::vector<Observation>& batch, std::vector<Action>& actions) override;
  bool needs_frames() const override { return false; }
  std::string name() const override;  // "oracle-direct" | "oracle-scan"
  OracleVariant variant() const { return variant_; }

 private:
  // Actions until success when taking `first` and then following rule(); a large number
  // when the episode would fail or when it would take at least `give_up` actions.
  int actions_to_success(const Episode& episode, AgentState state, Action first, int give_up) const;
  // Fallback when the rule fails after every first action: the first action of a shortest
  // successful action sequence (A* with the world's own step), if one is found in budget.
  std::optional<Action> search(const Episode& episode, const AgentState& state) const;
  double aim_heading(const Episode& episode, const Pose& pose) const;
  // Actions needed at least to reach the target: forward steps (exact bound), plus turns
  // (exact in open space; sliding along a wall can beat it).
  int lower_bound(const Episode& episode, const Pose& pose) const;
  int forward_steps_needed(const Episode& episode, const Pose& pose) const;

  EnvConfig config_;
  OracleVariant variant_;
  const Catalog* catalog_;
  double turn_;       // radians
  double clearance_;  // radius kept from wrong objects when aiming
};

}  // namespace raygate
