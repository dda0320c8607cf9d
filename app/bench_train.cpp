// `raygate bench train` and `raygate bench infer`: the networks' speed on synthetic data at
// the paper's resolution, with the machine's float GEMM rate measured in the same run.
#include <cstdio>
#include <memory>

#include "app/command.hpp"
#include "bench/train_bench.hpp"

namespace raygate::app {
namespace {

void add_network_bench(CLI::App& root, const std::string& what) {
  const bool train = what == "train";
  auto* cmd = bench_command(root).add_subcommand(
      what, train ? "Training samples/s (forward, Huber loss, backward, RMSProp) vs the GEMM roofline"
                  : "Batched inference frames/s (probabilities and GA attention) vs the GEMM roofline");
  auto o = std::make_shared<bench::NetworkBenchOptions>();
  auto json = std::make_shared<bool>(false);
  if (!train) o->batch = 64, o->steps = 10;
  cmd->add_option("--model", o->model, "Network: ga or concat")->capture_default_str()->check(CLI::IsMember({"ga", "concat"}));
  cmd->add_option("--batch", o->batch, "Minibatch size")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--steps", o->steps, "Timed steps (after the warm-up ones)")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--warmup", o->warmup, "Untimed steps first")->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--threads", o->threads, "Threads (0: all cores)")->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--height", o->height, "Frame height")->capture_default_str()->check(CLI::Range(44, 4096));
  cmd->add_option("--width", o->width, "Frame width")->capture_default_str()->check(CLI::Range(44, 4096));
  if (train) {
    cmd->add_option("--loss", o->loss, "Loss")->capture_default_str()->check(CLI::IsMember({"huber", "cross-entropy"}));
    cmd->add_option("--frame-instructions", o->frame_instructions,
                    "Samples per frame, sharing its convolutions (--batch frames per step; rates count frames)")
        ->capture_default_str()->check(CLI::PositiveNumber);
  }
  cmd->add_option("--gemm-seconds", o->gemm_seconds, "Time spent measuring the GEMM rate")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_flag("--json", *json, "Print one JSON object");
  cmd->callback([o, json, train] {
    const bench::NetworkBenchReport r = train ? bench::bench_train(*o) : bench::bench_infer(*o);
    std::fputs((*json ? bench::to_json(r) + "\n" : bench::to_text(r)).c_str(), stdout);
  });
}

void add_bench_train(CLI::App& root) { add_network_bench(root, "train"); }
void add_bench_infer(CLI::App& root) { add_network_bench(root, "infer"); }

}  // namespace
RAYGATE_COMMAND("bench-train", add_bench_train);
RAYGATE_COMMAND("bench-infer", add_bench_infer);
}  // namespace raygate::app
