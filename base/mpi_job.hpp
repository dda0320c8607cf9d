#pragma once
// The processes of one job. Started by mpirun or srun, raygate's processes are the ranks of
// one MPI job and split its work; started any other way it is a job of one process and MPI
// is never initialised, so a plain `raygate ...` starts and behaves as it always has.
#include <cstdint>
#include <string>
#include <vector>

namespace raygate::mpi {

struct Job {
  int rank = 0;
  int size = 1;
  int local_size = 1;  // ranks on this machine (sharing its cores)
  bool parallel() const { return size > 1; }
};

// This process's place in its job; initialises MPI on the first call when an MPI launcher
// started the process.
const Job& job();

// Finalises MPI if it was initialised (after the job's last collective call).
void finish();

// Stops every rank of the job with `code` (MPI_Abort): one failing rank must not leave the
// others waiting in a collective call. A job of one process just exits.
[[noreturn]] void abort_job(int code);

// Element-wise sums over the ranks, the result on every rank.
void sum(std::vector<uint64_t>& values);
void sum(std::vector<double>& values);
void sum(float* values, size_t count);

// Rank 0's value, on every rank.
uint64_t broadcast(uint64_t value);

// Returns once every rank has called it.
void barrier();

// The threads a rank takes for "all cores": its share of this machine's `cores`, so that
// the ranks started on one machine do not oversubscribe it.
int cores_per_rank(int cores);

// The half-open share [first, first + count) of `total` items that `rank` of `size` takes:
// contiguous, in rank order, sizes differing by at most one.
struct Share {
  uint64_t first = 0, count = 0;
};
Share share_of(uint64_t total, int rank, int size);

}  // namespace raygate::mpi
