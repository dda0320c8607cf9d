#include "base/mpi_job.hpp"

// The C API only: Open MPI's deprecated C++ bindings would need their own library.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <stdexcept>
#include <thread>

namespace raygate::mpi {
namespace {

// Open MPI's mpirun sets OMPI_COMM_WORLD_SIZE, PMIx launchers (Open MPI 4+, srun
// --mpi=pmix) PMIX_RANK, and srun with PMI-2 PMI_SIZE.
bool launched_by_mpi() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"})
    if (std::getenv(name)) return true;
  return false;
}

bool initialised = false;

// What job() and the collectives act on: the world, or the living Group's.
const Job* current = nullptr;
MPI_Comm current_comm = MPI_COMM_WORLD;

void check(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw std::runtime_error(std::string("MPI: ") + what + " failed");
}

}  // namespace

const Job& world() {
  static const Job j = [] {
    Job r;
    if (!launched_by_mpi()) return r;
    int provided = 0;
    // Each rank's OpenMP and rollout threads never call MPI; only the main thread does.
    check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
    initialised = true;
    // A failing call then returns its error instead of aborting with MPI's own text, and
    // raygate stops the job with one line naming the cause.
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    check(MPI_Comm_rank(MPI_COMM_WORLD, &r.rank), "MPI_Comm_rank");
    check(MPI_Comm_size(MPI_COMM_WORLD, &r.size), "MPI_Comm_size");
    MPI_Comm node;
    check(MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, r.rank, MPI_INFO_NULL, &node),
          "MPI_Comm_split_type");
    check(MPI_Comm_size(node, &r.local_size), "MPI_Comm_size");
    MPI_Comm_free(&node);
    return r;
  }();
  return j;
}

const Job& job() { return current ? *current : world(); }

Group::Group(int colour) {
  if (current) throw std::logic_error("an MPI group inside another");
  job_ = world();
  if (!world().parallel()) return;
  if (colour < 0) throw std::invalid_argument("a negative MPI group colour");
  MPI_Comm comm;
  check(MPI_Comm_split(MPI_COMM_WORLD, colour, world().rank, &comm), "MPI_Comm_split");
  MPI_Comm_set_errhandler(comm, MPI_ERRORS_RETURN);
  check(MPI_Comm_rank(comm, &job_.rank), "MPI_Comm_rank");
  check(MPI_Comm_size(comm, &job_.size), "MPI_Comm_size");
  current_comm = comm;
  current = &job_;
}

Group::~Group() {
  if (current != &job_) return;
  current = nullptr;
  MPI_Comm comm = current_comm;
  current_comm = MPI_COMM_WORLD;
  MPI_Comm_free(&comm);  // local in effect: no rank waits here for the others
}

void finish() {
  if (!initialised) return;
  initialised = false;
  MPI_Finalize();
}

void abort_job(int code) {
  if (initialised && world().parallel()) MPI_Abort(MPI_COMM_WORLD, code);
  finish();
  std::exit(code);
}

void sum(std::vector<uint64_t>& values) {
  if (!job().parallel() || values.empty()) return;
  check(MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_UINT64_T, MPI_SUM,
                      current_comm),
        "MPI_Allreduce");
}

void sum(std::vector<double>& values) {
  if (!job().parallel() || values.empty()) return;
  check(MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_DOUBLE, MPI_SUM,
                      current_comm),
        "MPI_Allreduce");
}

void sum(float* values, size_t count) {
  if (!job().parallel()) return;
  constexpr size_t kMaxCount = 1u << 30;  // MPI counts are int
  for (size_t at = 0; at < count; at += kMaxCount)
    check(MPI_Allreduce(MPI_IN_PLACE, values + at, static_cast<int>(std::min(kMaxCount, count - at)), MPI_FLOAT,
                        MPI_SUM, current_comm),
          "MPI_Allreduce");
}

uint64_t broadcast(uint64_t value) {
  if (job().parallel()) check(MPI_Bcast(&value, 1, MPI_UINT64_T, 0, current_comm), "MPI_Bcast");
  return value;
}

void barrier() {
  if (job().parallel()) check(MPI_Barrier(current_comm), "MPI_Barrier");
}

void idle_barrier() {
  if (!job().parallel()) return;
  MPI_Request request;
  check(MPI_Ibarrier(current_comm, &request), "MPI_Ibarrier");
  for (int done = 0;;) {
    check(MPI_Test(&request, &done, MPI_STATUS_IGNORE), "MPI_Test");
    if (done) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

int cores_per_rank(int cores) { return std::max(1, cores / world().local_size); }

Share share_of(uint64_t total, int rank, int size) {
  if (size < 1 || rank < 0 || rank >= size) throw std::invalid_argument("rank outside the job");
  const uint64_t n = static_cast<uint64_t>(size);
  const auto begin = [&](int r) {
    const uint64_t u = static_cast<uint64_t>(r);
    return total / n * u + std::min(u, total % n);
  };
  return {begin(rank), begin(rank + 1) - begin(rank)};
}

}  // namespace raygate::mpi
