#pragma once
// The accuracy of a checkpoint's policy on evaluation maps: the bridge from a file to
// eval/accuracy.hpp, shared by `raygate dagger` (MT after every round) and `raygate table`.
#include <cstdint>
#include <string>

#include "eval/accuracy.hpp"
#include "train/learned_policy.hpp"

namespace raygate::eval {

struct CheckpointEval {
  EnvConfig env;  // width and height must be the checkpoint's
  Mode mode = Mode::Easy;
  Split split = Split::Train;  // train: MT (MT-eval seeds); test: ZSL (ZSL-eval seeds)
  uint64_t episodes = 100;
  uint64_t seed = 1;  // evaluation run seed
  int threads = 0;
  train::ActionChoice actions = train::ActionChoice::greedy;
};

// Throws train::CheckpointError naming the file when it cannot be read or its image size
// is not env's.
AccuracyReport evaluate_checkpoint(const std::string& checkpoint, const CheckpointEval& options);

}  // namespace raygate::eval
