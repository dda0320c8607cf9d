// `raygate bench scale`: one process of N threads against N MPI ranks of one thread.
#include <unistd.h>

#include <climits>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "app/command.hpp"
#include "bench/scale_bench.hpp"

namespace raygate::app {
namespace {

std::string this_binary() {
  char path[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", path, sizeof path - 1);
  if (n <= 0) throw std::runtime_error("cannot find the raygate binary (/proc/self/exe)");
  return std::string(path, static_cast<size_t>(n));
}

void add_bench_scale(CLI::App& root) {
  auto o = std::make_shared<bench::ScaleBenchOptions>();
  auto json = std::make_shared<bool>(false);
  auto* cmd = bench_command(root).add_subcommand(
      "scale",
      "Generation frames/s and training states/s as one process of N threads and as N MPI ranks (mpirun -np N) "
      "of one thread each, the parallel efficiency, and the allreduce's time per training step");
  cmd->add_option("--ranks", o->ranks, "MPI ranks (and the one process's threads)")->capture_default_str()->check(CLI::Range(2, 1024));
  cmd->add_option("--generate-episodes", o->generate_episodes, "Hard episodes generated")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--train-episodes", o->train_episodes, "Easy episodes trained on for one epoch")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--batch", o->batch, "Global batch of the training runs")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_flag("--json", *json, "Print one JSON object");
  cmd->callback([o, json] {
    o->binary = this_binary();
    const bench::ScaleBenchResult r = bench::run_scale_bench(*o);
    std::fputs((*json ? r.to_json().dump() + "\n" : r.to_text()).c_str(), stdout);
  });
}

}  // namespace
RAYGATE_COMMAND("bench-scale", add_bench_scale);
}  // namespace raygate::app
