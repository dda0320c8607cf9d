// raygate table: the paper's accuracy table from an experiment preset (eval/table.hpp).
#include <algorithm>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "app/command.hpp"
#include "app/env_flags.hpp"
#include "base/mpi_job.hpp"
#include "eval/table.hpp"
#include "eval/table_jobs.hpp"
#include "eval/table_mpi.hpp"

namespace raygate::app {
namespace {

struct TableFlags {
  std::string config, out;
  int threads = 0, jobs = 1;
  std::vector<std::string> cells;
  int cell_index = -1;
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
      "A preset with \"seeds\" runs every cell once per seed; accuracy.md then gives each cell's mean over seeds "
      "with their spread. Rerunning skips finished cells and resumes a killed one");
  cmd->add_option("--config", f->config, "Experiment preset JSON (data/experiments/small.json, full.json, recurrent.json)")
      ->required();
  cmd->add_option("--out", f->out, "Results folder")->required();
  cmd->add_option("--threads", f->threads, "Threads (0 = all cores); with --jobs, each cell's (0: the cores shared out)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  auto* jobs = cmd->add_option("--jobs", f->jobs,
                               "Cells trained side by side, each in a process of its own (its progress in "
                               "OUT/cells/CELL/log.txt, its round lines here); 1: one after the other in this process. "
                               "On 2 cores, --jobs 2 --threads 1 finishes sooner than --threads 2, with other networks "
                               "(training is bitwise reproducible per thread count)")
                   ->capture_default_str()
                   ->check(CLI::PositiveNumber);
  auto* cell = cmd->add_option("--cell", f->cells,
                               "Train only this cell (repeatable), named as its folder in OUT/cells: ALGO-MODEL-MODE "
                               "at the preset's \"seed\" (e.g. dagger-ga-hard), ALGO-MODEL-MODE-sSEED at another of "
                               "its \"seeds\" (e.g. dagger-ga-hard-s2); the others are left out unless finished "
                               "earlier");
  auto* index = cmd->add_option("--cell-index", f->cell_index,
                                "Train only the preset's K-th cell (0-based, in the table's order: "
                                "seed by seed, mode by mode, BC before DAgger, Concat before GA): one cell per task of "
                                "a Slurm job array on a shared --out, --cell-index $SLURM_ARRAY_TASK_ID; then "
                                "--finished-only writes the whole table")
                   ->check(CLI::NonNegativeNumber)
                   ->excludes(cell);
  cmd->add_flag("--finished-only", f->finished_only,
                "Train nothing: write the table of the cells finished earlier in OUT; the others are left out "
                "('-' in a row that has other cells)")
      ->excludes(jobs)
      ->excludes(cell)
      ->excludes(index);
  cmd->add_flag("--quiet", f->quiet, "No progress on stderr");
  cmd->callback([f] {
    eval::TableRunOptions o;
    o.config = eval::ExperimentConfig::load(f->config);
    o.out_dir = f->out;
    // Side by side, the cores are shared out unless --threads says otherwise.
    o.threads = f->threads == 0 && f->jobs > 1 ? std::max(1, thread_count(0) / f->jobs) : thread_count(f->threads);
    o.progress = !f->quiet;
    o.finished_only = f->finished_only;
    o.only_cells = f->cells;
    if (f->cell_index >= 0) {
      const std::vector<std::string> names = eval::cell_names(o.config);
      if (static_cast<size_t>(f->cell_index) >= names.size())
        throw std::invalid_argument("--cell-index " + std::to_string(f->cell_index) + " is past the preset's " +
                                    std::to_string(names.size()) + " cells (0.." + std::to_string(names.size() - 1) +
                                    ")");
      o.only_cells = {names[static_cast<size_t>(f->cell_index)]};
    }
    const mpi::Job& world = mpi::world();
    if (world.parallel() && f->jobs > 1)
      throw std::invalid_argument("--jobs runs each cell in a process of its own; under mpirun the ranks train the "
                                  "cells (leave --jobs out)");
    o.command = (world.parallel() ? "mpirun -np " + std::to_string(world.size) + " " : std::string()) +
                "raygate table --config " + f->config + " --out " + f->out +
                (f->threads ? " --threads " + std::to_string(f->threads) : std::string()) +
                (f->jobs > 1 ? " --jobs " + std::to_string(f->jobs) : std::string()) +
                (f->finished_only ? " --finished-only" : "");
    for (const std::string& c : f->cells) o.command += " --cell " + c;
    if (f->cell_index >= 0) o.command += " --cell-index " + std::to_string(f->cell_index);
    eval::TableResult t;
    if (world.parallel()) {
      t = eval::run_table_mpi(o);
      if (world.rank != 0) return;  // rank 0 wrote the table and prints it
    } else if (f->jobs > 1) {
      eval::TableJobsOptions j;
      j.run = o;
      j.config_path = f->config;
      j.jobs = f->jobs;
      t = eval::run_table_jobs(j);
    } else {
      t = eval::run_table(o);
    }
    std::printf("%s", eval::to_markdown(t).c_str());
  });
}

}  // namespace

RAYGATE_COMMAND("table", add_table);

}  // namespace raygate::app
