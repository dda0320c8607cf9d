// `raygate bench memory`: peak RSS of `raygate train` on 1 shard vs several (streaming keeps
// it flat). Each run is a child process; its peak comes from wait4's rusage.
#include <cstdio>

#include "app/command.hpp"
#include "bench/train_memory_bench.hpp"

namespace raygate::app {
namespace {

void add_bench_memory(CLI::App& root) {
  auto* cmd = bench_command(root).add_subcommand(
      "memory", "Peak memory of `raygate train` on 1 shard vs several: bounded independently of dataset size");
  auto o = std::make_shared<bench::TrainMemoryOptions>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("--shards", o->shard_counts, "Shard counts to compare (each run trains on that many)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--episodes", o->data.episodes, "Episodes per synthetic shard")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--steps", o->data.steps_per_episode, "States per episode")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--height", o->data.height, "Frame height")->capture_default_str()->check(CLI::Range(8, 4096));
  cmd->add_option("--width", o->data.width, "Frame width")->capture_default_str()->check(CLI::Range(8, 4096));
  cmd->add_option("--model", o->model, "Network")->capture_default_str()->check(CLI::IsMember({"ga", "concat"}));
  cmd->add_option("--batch", o->batch, "Minibatch size")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--epochs", o->epochs, "Epochs per run")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--threads", o->threads, "Threads per run (0: all cores)")->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--work-dir", o->work_dir, "Folder for the synthetic shards and checkpoints (default: a temporary one, removed)");
  cmd->add_flag("--json", *json, "Print one JSON object");
  cmd->callback([o, json] {
    const bench::TrainMemoryReport r = bench::run_train_memory_bench(*o);
    std::fputs((*json ? bench::to_json(r) + "\n" : bench::to_text(r)).c_str(), stdout);
  });
}

}  // namespace
RAYGATE_COMMAND("bench-memory", add_bench_memory);
}  // namespace raygate::app
