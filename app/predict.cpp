// raygate predict: a checkpoint's action probabilities (and GA attention) for every state
// of a dataset, in dataset order.
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "app/command.hpp"
#include "train/predict.hpp"

namespace raygate::app {
namespace {

void add_predict(CLI::App& root) {
  auto o = std::make_shared<train::PredictOptions>();
  auto json = std::make_shared<bool>(false);
  auto quiet = std::make_shared<bool>(false);
  auto* cmd = root.add_subcommand(
      "predict",
      "Run a checkpoint on every state of a dataset (in dataset order) and write probabilities [N,3], for GA "
      "the attention vectors [N,64], the argmax, the oracle's action, and the shard/row of each state");
  cmd->add_option("--checkpoint", o->checkpoint, "Checkpoint (HDF5) written by raygate train")->required();
  cmd->add_option("--data", o->data, "Dataset folders (or shard files)")->required();
  cmd->add_option("--out", o->out, "Predictions file to write (HDF5)")->required();
  cmd->add_option("--batch", o->batch, "States per forward pass")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--threads", o->threads, "Threads (0 = all cores)")->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_flag("--quiet", *quiet, "No progress on stderr");
  cmd->add_flag("--json", *json, "Print a JSON summary on stdout");
  cmd->callback([o, json, quiet] {
    o->progress = !*quiet;
    const train::PredictResult r = train::predict(*o);
    if (*json)
      std::printf("%s\n", nlohmann::json({{"out", o->out}, {"states", r.states}, {"shards", r.shards},
                                          {"model", r.model_kind}, {"accuracy", r.accuracy}})
                              .dump()
                              .c_str());
    else
      std::printf("wrote %s: %zu states from %zu shards (%s model), action accuracy %.4f\n", o->out.c_str(), r.states,
                  r.shards, r.model_kind.c_str(), r.accuracy);
  });
}

}  // namespace

RAYGATE_COMMAND("predict", add_predict);

}  // namespace raygate::app
