// `raygate verify DIR|FILE`: schema and checksums of every shard, one line each.
#include <cstdio>
#include <stdexcept>

#include "app/command.hpp"
#include "dataset/shard.hpp"
#include "dataset/verify.hpp"

namespace raygate::app {
namespace {

void add_verify(CLI::App& root) {
  auto* cmd = root.add_subcommand(
      "verify", "Check every shard of a dataset folder (or one file): schema, values, the checksum of every "
                "array and every frame chunk, and that every frame decompresses. Prints one line per shard "
                "(ok, or the first bad item) and exits non-zero when any shard is bad");
  auto path = std::make_shared<std::string>();
  auto threads = std::make_shared<int>(1);
  auto quick = std::make_shared<bool>(false);
  cmd->add_option("path", *path, "Dataset folder (every complete *.h5 in it) or one shard file")->required();
  cmd->add_option("--threads", *threads, "Threads that checksum and decompress frames")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_flag("--quick", *quick, "Check chunk checksums only, without decompressing every frame");
  cmd->callback([=] {
    const auto shards = dataset::list_shards(*path);
    size_t bad = 0;
    for (const auto& shard : shards) {
      const auto r = dataset::verify_shard(shard, {*threads, !*quick});
      if (r.ok)
        std::printf("ok   %s (%zu episodes, %zu frames)\n", shard.c_str(), r.episodes, r.steps);
      else
        std::printf("BAD  %s\n", r.problem.c_str());
      std::fflush(stdout);
      bad += !r.ok;
    }
    for (const auto& t : dataset::list_temporaries(*path))
      std::printf("note %s: temporary file of an unfinished writer (not a shard; safe to delete once no writer runs)\n",
                  t.c_str());
    if (bad) throw std::runtime_error(std::to_string(bad) + " of " + std::to_string(shards.size()) + " shards are bad");
  });
}

}  // namespace

RAYGATE_COMMAND("verify", add_verify);

}  // namespace raygate::app
