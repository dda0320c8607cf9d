#pragma once
// DAgger's mixture: at each step the oracle acts with probability beta, the learner
// otherwise. The coin is a hash of (episode seed, step), so the same episode and step always
// give the same choice, whatever the batch or thread.
#include "dataset/records.hpp"
#include "generator/policy.hpp"

namespace raygate {

class MixturePolicy final : public Policy {
 public:
  // beta in [0, 1]; `learner` may be null only when beta is 1. Both must outlive this.
  MixturePolicy(Policy& oracle, Policy* learner, double beta);

  // True when the oracle chooses the action of `episode` at `step` (0 = first action).
  bool oracle_acts(const Episode& episode, int step) const;
  dataset::Actor actor(const Episode& episode, int step) const {
    return oracle_acts(episode, step) ? dataset::Actor::Oracle : dataset::Actor::Learner;
  }

  // Asks each policy only for its own share of the batch; thread-safe when both are.
  void act(const std::vector<Observation>& batch, std::vector<Action>& actions) override;
  bool has_memory() const override;
  bool needs_frames() const override;
  std::string name() const override;  // "mixture(oracle-direct, <learner>, beta=0.5)"
  double beta() const { return beta_; }

 private:
  Policy* oracle_;
  Policy* learner_;
  double beta_;
};

// The coin of MixturePolicy: uniform in [0, 1) from (seed, step).
double mixture_coin(uint64_t episode_seed, int step);

}  // namespace raygate
