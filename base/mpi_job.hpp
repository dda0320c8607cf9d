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

// This process's place in the ranks it works with: the whole job's (world()), or while a
// Group lives, that group's. sum, broadcast and barrier act on the same ranks, so code that
// trains one network data-parallel over job() trains it over a group unchanged. Initialises
// MPI on the first call when an MPI launcher started the process.
const Job& job();

// This process's place in the whole job, whatever Group lives.
const Job& world();

// While it lives, job(), sum, broadcast and barrier act on the ranks of the world that gave
// the same `colour` (ranked in world order); its end restores the world. Every rank of the
// world must construct one together (MPI_Comm_split is collective), and not nest them.
// local_size stays the machine's: the machine's cores are shared by all the ranks on it,
// whichever group they are in. In a job of one process it does nothing (no MPI).
class Group {
 public:
  explicit Group(int colour);
  ~Group();
  Group(const Group&) = delete;
  Group& operator=(const Group&) = delete;

 private:
  Job job_;  // the communicator itself is mpi_job.cpp's (mpi.h stays out of this header)
};

// Finalises MPI if it was initialised (after the job's last collective call).
void finish();

// Stops every rank of the whole job with `code` (MPI_Abort on the world, in a Group too):
// one failing rank must not leave the others waiting in a collective call. A job of one
// process just exits.
[[noreturn]] void abort_job(int code);

// Element-wise sums over the ranks, the result on every rank.
void sum(std::vector<uint64_t>& values);
void sum(std::vector<double>& values);
void sum(float* values, size_t count);

// Rank 0's value, on every rank.
uint64_t broadcast(uint64_t value);

// Returns once every rank has called it.
void barrier();

// barrier() for a wait that may last minutes (ranks done with their share while others
// train): it sleeps between polls (MPI_Ibarrier, MPI_Test every 10 ms) where MPI_Barrier
// would spin and take a core from the ranks still working on the same machine.
void idle_barrier();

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
