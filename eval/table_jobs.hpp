#pragma once
// `raygate table --jobs N`: a preset's unfinished cells side by side, N at a time, each in a
// process of its own (`raygate table --cell NAME`, its progress in cells/NAME/log.txt), then
// the table of them all. Processes rather than threads: each cell trains at its own thread
// count exactly as it would alone (the same network, bit for bit), keeps its own log, and a
// failing cell leaves the others running. On 2 cores two cells at 1 thread each finish sooner
// than one after the other at 2 threads, whose products do not scale twice.
#include <string>

#include "eval/table.hpp"

namespace raygate::eval {

struct TableJobsOptions {
  TableRunOptions run;      // run.threads: each cell's; run.progress: this process's lines
  std::string config_path;  // the preset file, handed to each cell's process
  std::string executable;   // the raygate binary; empty: this process's own (/proc/self/exe)
  int jobs = 2;             // cells at once (>= 1)
};

// Runs the cells not finished earlier, then writes and returns the table of the finished
// ones (all of them unless one failed). Throws after writing that table when a cell's
// process failed, naming the cell and its log; no cell starts after a failure.
TableResult run_table_jobs(const TableJobsOptions& options);

}  // namespace raygate::eval
