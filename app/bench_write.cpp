// raygate bench write: the shard writer's frame coding on real rendered frames, beside
// libdeflate level 1 on the same frames (the reference), by CPU time per core.
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "app/command.hpp"
#include "app/env_flags.hpp"
#include "bench/oracle_frames.hpp"
#include "bench/write_bench.hpp"

namespace raygate::app {
namespace {

struct BenchWriteFlags {
  long long frames = 3000;
  int threads = 2;
  bool json = false;
};

void add_bench_write(CLI::App& root) {
  auto f = std::make_shared<BenchWriteFlags>();
  auto* cmd = bench_command(root).add_subcommand(
      "write",
      "Frame coding of the shard writer on oracle frames of hard episodes at 300x168: MB/s per core and share "
      "of raw bytes, beside libdeflate level 1 on the same frames, then a real shard written with N threads");
  cmd->add_option("--frames", f->frames, "frames to render and write")->capture_default_str();
  cmd->add_option("--threads", f->threads, "writer threads")->capture_default_str();
  cmd->add_flag("--json", f->json, "print one JSON object");
  cmd->callback([f] {
    const EnvConfig config;
    const int frames = static_cast<int>(positive_count(f->frames, "--frames"));
    bench::WriteBenchOptions o;
    o.threads = thread_count(f->threads);
    const auto r = bench::run_write_bench(bench::oracle_frames(frames, config), config.height, config.width, o);
    if (f->json) std::printf("%s\n", r.to_json().dump().c_str());
    else std::printf("%s\n", r.to_text().c_str());
  });
}

}  // namespace

RAYGATE_COMMAND("bench write", add_bench_write);

}  // namespace raygate::app
