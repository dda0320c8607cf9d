#include "eval/checkpoint_accuracy.hpp"

#include "train/checkpoint.hpp"

namespace raygate::eval {

AccuracyReport evaluate_checkpoint(const std::string& checkpoint, const CheckpointEval& c) {
  auto policy = train::load_learned_policy(checkpoint, c.threads, c.actions);
  if (policy->height() != c.env.height || policy->width() != c.env.width)
    throw train::CheckpointError(checkpoint + ": checkpoint image size " + std::to_string(policy->height()) + "x" +
                                 std::to_string(policy->width()) + ", evaluation renders " +
                                 std::to_string(c.env.height) + "x" + std::to_string(c.env.width));
  EvalOptions o;
  o.config = c.env;
  o.mode = c.mode;
  o.split = c.split;
  o.episodes = c.episodes;
  o.seed = c.seed;
  o.threads = c.threads;
  o.parallelism = RolloutParallelism::InsidePolicy;  // the network batches its own inference
  return evaluate_accuracy(o, *policy);
}

}  // namespace raygate::eval
