// `raygate bench recurrent`: the recurrent network's training cost per sample beside GA's.
#include <cstdio>
#include <memory>

#include "app/command.hpp"
#include "bench/recurrent_bench.hpp"

namespace raygate::app {
namespace {

void add_bench_recurrent(CLI::App& root) {
  auto* cmd = bench_command(root).add_subcommand(
      "recurrent", "Training cost per sample of the recurrent GA network (ga-lstm) beside GA's, alternating step by step");
  auto o = std::make_shared<bench::RecurrentBenchOptions>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("--batch", o->batch, "Samples (frames) per step, both networks")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--episodes", o->episodes, "Episodes per recurrent batch (batch / episodes steps each)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--steps", o->steps, "Timed steps of each network (after the warm-up ones)")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--warmup", o->warmup, "Untimed steps first")->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--threads", o->threads, "Threads (0: all cores)")->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--height", o->height, "Frame height")->capture_default_str()->check(CLI::Range(44, 4096));
  cmd->add_option("--width", o->width, "Frame width")->capture_default_str()->check(CLI::Range(44, 4096));
  cmd->add_flag("--json", *json, "Print one JSON object");
  cmd->callback([o, json] {
    const bench::RecurrentBenchReport r = bench::bench_recurrent(*o);
    std::fputs((*json ? bench::to_json(r) + "\n" : bench::to_text(r)).c_str(), stdout);
  });
}

}  // namespace
RAYGATE_COMMAND("bench-recurrent", add_bench_recurrent);
}  // namespace raygate::app
