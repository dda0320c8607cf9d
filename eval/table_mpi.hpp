#pragma once
// `mpirun -np N raygate table`: the cells left to train spread over the ranks. With L cells
// left, the N ranks form G = min(N, L) groups of contiguous ranks (mpi::share_of: group g is
// ranks g*N/G to (g+1)*N/G - 1, so a group stays on one machine when mpirun places ranks
// machine by machine); group g trains cells g, g+G, g+2G... of the L in the table's order,
// each data-parallel over its ranks (one rank: exactly as one process would). Every rank
// then waits for the others, and rank 0 writes the table of every finished cell.
#include "eval/table.hpp"

namespace raygate::eval {

// Runs the table of `options` over the ranks of mpi::world() (every rank calls it with the
// same options). Returns the table on rank 0, an empty one on the others. A rank that sees
// other finished cells than rank 0 (an --out that is not shared) throws naming itself.
TableResult run_table_mpi(const TableRunOptions& options);

}  // namespace raygate::eval
