#pragma once
// Batches of whole episodes, for the recurrent network: it learns through time, so an
// episode's states stay together and in step order. An epoch shuffles the episodes (not
// the states), mirrors whole episodes (the same coin for all of an episode's states), and
// cuts the order into batches of whole episodes of about `batch` states each. Seeded by
// (seed, epoch) like the per-state plans, so resume needs no state beyond them.
#include <cstdint>
#include <vector>

#include "train/batches.hpp"

namespace raygate::train {

// `states` grouped into their episodes: each episode's states in step order, episodes in
// the order their first state comes in `states`.
std::vector<std::vector<StateRef>> episodes_of(const TrainingData& data, const std::vector<StateRef>& states);

// One epoch's plan (BatchPlan::episode_lengths and batch_ends filled): the episodes in a
// Fisher-Yates order of (seed, epoch) when `shuffle`, else as given; each mirrored with
// probability 1/2 when `mirror`. A batch takes episodes while it has fewer than `batch` states.
BatchPlan episode_plan(const std::vector<std::vector<StateRef>>& episodes, int batch, bool shuffle, bool mirror,
                       uint64_t seed, int epoch);

// The instruction of each episode of a whole-episode batch (Batch::lengths): its first
// state's tokens, one list per episode, as RecurrentNetwork::forward takes them.
std::vector<std::vector<int>> episode_instructions(const Batch& b);

}  // namespace raygate::train
