// raygate bench generate: end-to-end recorded frames/s and bytes on disk.
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "app/command.hpp"
#include "app/env_flags.hpp"
#include "bench/generate_bench.hpp"
#include "generator/seeds.hpp"
#include "oracle/oracle.hpp"

namespace raygate::app {
namespace {

struct BenchGenerateFlags {
  long long episodes = 1000;
  int threads = 0;
  std::string mode = "hard", oracle = "direct";
  int width = 300, height = 168;
  bool json = false;
};

void add_bench_generate(CLI::App& root) {
  auto f = std::make_shared<BenchGenerateFlags>();
  auto* cmd = bench_command(root).add_subcommand(
      "generate",
      "End-to-end recorded frames/s of oracle demonstrations into a real shard (in a temporary folder), bytes "
      "on disk as a share of raw frames, and the time in rollouts/rendering vs the shard writer");
  cmd->add_option("--episodes", f->episodes, "episodes to record")->capture_default_str();
  cmd->add_option("--threads", f->threads, "threads (0 = all cores)")->capture_default_str();
  cmd->add_option("--mode", f->mode, "easy | medium | hard")->capture_default_str();
  cmd->add_option("--oracle", f->oracle, "oracle variant: direct | scan")->capture_default_str();
  cmd->add_option("--width", f->width, "frame width")->capture_default_str();
  cmd->add_option("--height", f->height, "frame height")->capture_default_str();
  cmd->add_flag("--json", f->json, "print one JSON object");
  cmd->callback([f] {
    bench::GenerateBenchOptions o;
    o.episodes = positive_count(f->episodes, "--episodes");
    if (o.episodes > kMaxEpisodesPerRun) throw std::runtime_error("--episodes must be at most 2^24");
    o.threads = thread_count(f->threads);
    o.mode = parse_mode(f->mode);
    parse_oracle_variant(f->oracle);
    o.oracle = f->oracle;
    o.width = f->width;
    o.height = f->height;
    const auto r = bench::run_generate_bench(o);
    if (f->json) std::printf("%s\n", r.to_json().dump().c_str());
    else std::printf("%s", r.to_text().c_str());
  });
}

}  // namespace

RAYGATE_COMMAND("bench generate", add_bench_generate);

}  // namespace raygate::app
