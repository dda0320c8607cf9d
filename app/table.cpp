// raygate table: the paper's accuracy table from an experiment preset (eval/table.hpp).
#include <cstdio>
#include <memory>

#include "app/command.hpp"
#include "app/env_flags.hpp"
#include "eval/table.hpp"

namespace raygate::app {
namespace {

struct TableFlags {
  std::string config, out;
  int threads = 0;
  bool quiet = false, finished_only = false;
};

void add_table(CLI::App& root) {
  auto f = std::make_shared<TableFlags>();
  auto* cmd = root.add_subcommand(
      "table",
      "Run the experiment grid of a preset (BC/DAgger x Concat/GA x modes; each cell a resumable `raygate dagger` "
      "run), evaluate each final network on MT (train instructions, MT-eval maps) and ZSL (test instructions, "
      "ZSL-eval maps), add the oracle's accuracy as an upper bound, and write OUT/accuracy.md (the paper's layout, "
      "95% Wilson intervals, the paper's numbers beside), accuracy.csv, accuracy.json and learning_curve.png. "
      "Rerunning skips finished cells and resumes a killed one");
  cmd->add_option("--config", f->config, "Experiment preset JSON (data/experiments/small.json, full.json)")
      ->required();
  cmd->add_option("--out", f->out, "Results folder")->required();
  cmd->add_option("--threads", f->threads, "Threads (0 = all cores)")->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_flag("--finished-only", f->finished_only,
                "Train nothing: write the table of the cells finished earlier in OUT; the others are left out "
                "('-' in a row that has other cells)");
  cmd->add_flag("--quiet", f->quiet, "No progress on stderr");
  cmd->callback([f] {
    eval::TableRunOptions o;
    o.config = eval::ExperimentConfig::load(f->config);
    o.out_dir = f->out;
    o.threads = thread_count(f->threads);
    o.progress = !f->quiet;
    o.finished_only = f->finished_only;
    o.command = "raygate table --config " + f->config + " --out " + f->out +
                (f->threads ? " --threads " + std::to_string(f->threads) : std::string()) +
                (f->finished_only ? " --finished-only" : "");
    const eval::TableResult t = eval::run_table(o);
    std::printf("%s", eval::to_markdown(t).c_str());
  });
}

}  // namespace

RAYGATE_COMMAND("table", add_table);

}  // namespace raygate::app
