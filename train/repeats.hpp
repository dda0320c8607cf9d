#pragma once
// Repeated states: a greedy learner that loops in a DAgger round (eval/loops.hpp) records the
// same two or three states again and again until T. Those rows are the same training
// sample each time (the same frame, instruction and label), and in the rounds where the
// learner drives they were half of all states (docs/notes/2026-12-12-loops.md). Leaving the repeats
// out trains on each distinct sample of an episode once.
#include <vector>

#include "train/batches.hpp"

namespace raygate::train {

// `states` without those that repeat an earlier state of the same episode: the same frame
// (compared by its stored chunk, byte for byte) and the same oracle label. Order is kept.
std::vector<StateRef> without_repeats(const TrainingData& data, const std::vector<StateRef>& states);

}  // namespace raygate::train
