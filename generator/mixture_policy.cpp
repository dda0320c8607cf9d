#include "generator/mixture_policy.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "generator/random.hpp"

namespace raygate {

double mixture_coin(uint64_t episode_seed, int step) { return step_coin(episode_seed, step, 0x6A09E667F3BCC909ull); }

MixturePolicy::MixturePolicy(Policy& oracle, Policy* learner, double beta)
    : oracle_(&oracle), learner_(learner), beta_(beta) {
  if (!(beta >= 0 && beta <= 1)) throw std::invalid_argument("beta must be in [0, 1], got " + std::to_string(beta));
  if (!learner && beta < 1) throw std::invalid_argument("a mixture with beta < 1 needs a learner");
}

bool MixturePolicy::oracle_acts(const Episode& episode, int step) const {
  return mixture_coin(episode.seed, step) < beta_;
}

void MixturePolicy::act(const std::vector<Observation>& batch, std::vector<Action>& actions) {
  actions.resize(batch.size());
  std::vector<Observation> part[2];
  std::vector<size_t> where[2];
  for (size_t i = 0; i < batch.size(); ++i) {
    const int who = oracle_acts(*batch[i].episode, batch[i].state->steps) ? 0 : 1;
    part[who].push_back(batch[i]);
    where[who].push_back(i);
  }
  Policy* policies[2] = {oracle_, learner_};
  std::vector<Action> out;
  if (has_memory()) {
    // A learner with memory sees every step, also those the oracle takes.
    learner_->act(batch, out);
    if (out.size() != batch.size()) throw std::runtime_error("policy " + learner_->name() + " returned a wrong number of actions");
    for (size_t i = 0; i < batch.size(); ++i) actions[i] = out[i];
    part[1].clear();
  }
  for (int who = 0; who < 2; ++who) {
    if (part[who].empty()) continue;
    policies[who]->act(part[who], out);
    if (out.size() != part[who].size())
      throw std::runtime_error("policy " + policies[who]->name() + " returned a wrong number of actions");
    for (size_t k = 0; k < out.size(); ++k) actions[where[who][k]] = out[k];
  }
}

bool MixturePolicy::has_memory() const { return learner_ && beta_ < 1 && learner_->has_memory(); }

bool MixturePolicy::needs_frames() const {
  return oracle_->needs_frames() || (learner_ && beta_ < 1 && learner_->needs_frames());
}

std::string MixturePolicy::name() const {
  char b[32];
  std::snprintf(b, sizeof b, "%g", beta_);
  return "mixture(" + oracle_->name() + ", " + (learner_ ? learner_->name() : std::string("none")) + ", beta=" + b + ")";
}

}  // namespace raygate
