// raygate generate: oracle demonstrations of one mode and split into one new shard.
#include <cstdio>
#include <memory>

#include "app/command.hpp"
#include "app/env_flags.hpp"
#include "generator/seeds.hpp"
#include "oracle/demonstrations.hpp"
#include "oracle/oracle.hpp"

namespace raygate::app {
namespace {

struct GenerateFlags {
  std::string mode, split = "train", out, oracle = "direct";
  long long episodes = 0, seed = 0;
  int threads = 0, batch = 16;
  bool quiet = false;
  EnvFlags env;
};

void add_generate(CLI::App& root) {
  auto f = std::make_shared<GenerateFlags>();
  auto* cmd = root.add_subcommand(
      "generate",
      "Record oracle demonstrations into one new HDF5 shard of a dataset folder: episode i uses the map "
      "seed episode_seed(train stream, --seed, i); every state's frame is stored with the oracle's action");
  cmd->add_option("--mode", f->mode, "easy | medium | hard")->required();
  cmd->add_option("--split", f->split, "train (the 55 train instructions) | test (the 15 zero-shot ones)")->capture_default_str();
  cmd->add_option("--episodes", f->episodes, "number of episodes (1 .. 2^24)")->required();
  cmd->add_option("--seed", f->seed, "run seed in [0, 2^32); the shard name carries it")->capture_default_str();
  cmd->add_option("--out", f->out, "dataset folder (created when missing); an existing shard is never overwritten")
      ->required();
  cmd->add_option("--oracle", f->oracle,
                  "oracle variant that acts and labels: direct (turns the shorter way) | scan (turns left while "
                  "the target is out of view, imitable without memory)")->capture_default_str();
  cmd->add_option("--threads", f->threads, "threads (0 = all cores)")->capture_default_str();
  cmd->add_option("--batch", f->batch, "episodes stepped in lockstep per thread")->capture_default_str();
  cmd->add_flag("--quiet", f->quiet, "no progress line on stderr");
  add_env_flags(*cmd, f->env);
  cmd->callback([f] {
    GenerateOptions o;
    o.config = env_config(f->env);
    o.mode = parse_mode(f->mode);
    o.split = parse_split(f->split);
    o.episodes = positive_count(f->episodes, "--episodes");
    if (o.episodes > kMaxEpisodesPerRun)
      throw std::runtime_error("--episodes must be at most 2^24 per shard, got " + std::to_string(o.episodes));
    o.seed = run_seed(f->seed);
    o.out_dir = f->out;
    parse_oracle_variant(f->oracle);  // fails early on an unknown variant
    o.oracle = f->oracle;
    o.threads = thread_count(f->threads);
    o.batch_size = static_cast<int>(positive_count(f->batch, "--batch"));
    o.progress = !f->quiet;
    const GenerateSummary s = generate_shard(o);
    std::printf("%s\n", s.to_string().c_str());
  });
}

}  // namespace

RAYGATE_COMMAND("generate", add_generate);

}  // namespace raygate::app
