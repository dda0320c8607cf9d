// The table over the ranks of an MPI job (eval/table_mpi.hpp).
#include "eval/table_mpi.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <set>
#include <stdexcept>

#include "base/fnv1a.hpp"
#include "base/mpi_job.hpp"
#include "train/nn/threads.hpp"

namespace raygate::eval {
namespace {

void say(bool on, const std::string& text) {
  if (on) std::fprintf(stderr, "table: %s\n", text.c_str());
}

// "rank 2", "ranks 0-1".
std::string ranks_text(const mpi::Share& s) {
  if (s.count == 1) return "rank " + std::to_string(s.first);
  return "ranks " + std::to_string(s.first) + "-" + std::to_string(s.first + s.count - 1);
}

// The table of the cells finished in OUT (and the oracle's rows, evaluated when missing),
// training nothing and writing no table files.
TableResult listing(const TableRunOptions& options) {
  TableRunOptions l = options;
  l.finished_only = true;
  l.progress = false;
  l.write_files = false;
  return run_table(l);
}

}  // namespace

TableResult run_table_mpi(const TableRunOptions& options) {
  const mpi::Job& world = mpi::world();
  const auto start = std::chrono::steady_clock::now();
  const bool progress = options.progress && world.rank == 0;

  // Rank 0 first, so that a missing oracle row is evaluated once; the others then find it.
  TableResult before;
  if (world.rank == 0) before = listing(options);
  mpi::idle_barrier();
  if (world.rank != 0) before = listing(options);
  std::set<std::string> finished;
  for (const CellResult& c : before.cells) finished.insert(cell_name(options.config, c.algo, c.model, c.mode, c.seed));
  std::vector<std::string> pending;
  std::string all;
  for (const std::string& name : cell_names(options.config))
    if (options.may_train(name) && !finished.count(name)) {
      pending.push_back(name);
      all += name + "\n";
    }
  // Every rank must split the same cells: a folder not shared would give each its own.
  const uint64_t digest = fnv1a(all.data(), all.size());
  if (mpi::broadcast(digest) != digest)
    throw std::runtime_error("finds other cells left to train in " + options.out_dir +
                             " than rank 0 does (--out must be a folder every rank shares)");

  const int left = static_cast<int>(pending.size());
  const int groups = std::min(world.size, left);
  const int threads = train::nn::threads_for(options.threads);
  for (const OracleRow& row : before.oracle) say(progress, oracle_line(row));
  say(progress, std::to_string(finished.size()) + " cells finished earlier, " + std::to_string(left) + " to train on " +
                    std::to_string(world.size) + " ranks in " + std::to_string(groups) +
                    (groups == 1 ? " group" : " groups") + " at " + std::to_string(threads) +
                    (threads == 1 ? " thread" : " threads") + " per rank");
  int mine = -1;
  for (int g = 0; g < groups; ++g) {
    const mpi::Share ranks = mpi::share_of(static_cast<uint64_t>(world.size), g, groups);
    std::string cells;
    for (int i = g; i < left; i += groups) cells += (cells.empty() ? "" : ", ") + pending[static_cast<size_t>(i)];
    say(progress, "group " + std::to_string(g) + " (" + ranks_text(ranks) + "): " + cells);
    if (static_cast<uint64_t>(world.rank) >= ranks.first && static_cast<uint64_t>(world.rank) < ranks.first + ranks.count)
      mine = g;
  }

  if (groups > 0) {
    const mpi::Group group(mine);
    const std::string by =
        "group " + std::to_string(mine) + " (" +
        ranks_text(mpi::share_of(static_cast<uint64_t>(world.size), mine, groups)) + ")";
    for (int i = mine; i < left; i += groups) {
      // A DAgger cell copies its BC cell's round 1 only when that cell is not being trained
      // by another group meanwhile: whether the copy happens must not depend on timing.
      const std::string bc = first_round_source(options.config, pending[static_cast<size_t>(i)]);
      const auto at = std::find(pending.begin(), pending.end(), bc);
      const bool copy = at == pending.end() || (at - pending.begin()) % groups == mine;
      train_cell(options, pending[static_cast<size_t>(i)], by, copy);
    }
  }
  mpi::idle_barrier();  // every cell's result.json is in place
  if (world.rank != 0) return {};

  TableResult t = listing(options);
  t.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  write_table(options.out_dir, t);
  return t;
}

}  // namespace raygate::eval
