#pragma once
// A minibatch (train/batches.hpp) through either network: a feed-forward one sees each
// sample alone, the recurrent one each episode of a whole-episode batch from its first step.
// What the trainer and predict run.
#include "train/batches.hpp"
#include "train/episode_batches.hpp"
#include "train/model.hpp"
#include "train/recurrent_model.hpp"

namespace raygate::train {

inline void forward(Model& model, const Batch& b) {
  model.forward(b.images.data(), b.tokens, b.layout, b.frame_of);
}

inline void forward(RecurrentModel& model, const Batch& b) {
  model.forward(b.images.data(), episode_instructions(b), b.lengths, b.layout);
}

}  // namespace raygate::train
