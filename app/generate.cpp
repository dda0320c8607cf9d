// raygate generate: oracle demonstrations of one mode and split into one new shard.
#include <cinttypes>
#include <cstdio>
#include <memory>
#include <vector>

#include "app/command.hpp"
#include "app/env_flags.hpp"
#include "base/mpi_job.hpp"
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

// Rank 0 prints one line for the whole job: its shards and episodes summed over the ranks.
void print_job_summary(const GenerateSummary& s, const std::string& out_dir, const mpi::Job& job) {
  const bool wrote = s.episodes > 0 && !s.kept;
  std::vector<uint64_t> sums{wrote, s.kept, s.episodes, s.states, s.successes, s.wrong_object, s.timeouts,
                             s.bytes_on_disk};
  mpi::sum(sums);
  if (job.rank != 0) return;
  const double n = sums[2] > 0 ? static_cast<double>(sums[2]) : 1;
  std::printf("%d ranks: %" PRIu64 " shards written into %s, %" PRIu64 " kept from an earlier run; %" PRIu64
              " episodes, %" PRIu64 " frames (success %.1f%%, wrong object %.1f%%, timeout %.1f%%); %.1f MB on disk\n",
              job.size, sums[0], out_dir.c_str(), sums[1], sums[2], sums[3], 100 * sums[4] / n, 100 * sums[5] / n,
              100 * sums[6] / n, sums[7] / 1e6);
}

void add_generate(CLI::App& root) {
  auto f = std::make_shared<GenerateFlags>();
  auto* cmd = root.add_subcommand(
      "generate",
      "Record oracle demonstrations into one new HDF5 shard of a dataset folder: episode i uses the map "
      "seed episode_seed(train stream, --seed, i); every state's frame is stored with the oracle's action. "
      "Under mpirun each rank records its share of the episodes into a shard of its own, and a rerun keeps "
      "the shards already written");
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
    const mpi::Job& job = mpi::job();
    if (!job.parallel()) {
      std::printf("%s\n", generate_shard(o).to_string().c_str());
      return;
    }
    // Under mpirun each rank records its contiguous share of the episodes into a shard of
    // its own; episode i keeps the seed it has in a one-process run.
    const mpi::Share share = mpi::share_of(o.episodes, job.rank, job.size);
    o.first_episode = share.first;
    o.episodes = share.count;
    o.progress = o.progress && job.rank == 0;
    o.keep_existing = true;
    GenerateSummary s;
    if (share.count > 0) s = generate_shard(o);
    print_job_summary(s, o.out_dir, job);
  });
}

}  // namespace

RAYGATE_COMMAND("generate", add_generate);

}  // namespace raygate::app
