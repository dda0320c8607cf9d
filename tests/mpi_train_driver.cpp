// The trainer under mpirun with one rank's weights nudged after its first batch, as a
// fault that nothing else can make: the digest check after the epoch must stop the job and
// name that rank. A program of its own that tests/mpi_train_test.cpp starts; CTest never
// runs it as a test. Usage: mpi_train_driver DATA OUT NUDGED_RANK
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "base/mpi_job.hpp"
#include "train/trainer.hpp"

int main(int argc, char** argv) {
  using namespace raygate;
  if (argc != 4) {
    std::fprintf(stderr, "usage: mpi_train_driver DATA OUT NUDGED_RANK\n");
    return 2;
  }
  const mpi::Job& job = mpi::job();
  try {
    train::TrainOptions o;
    o.data = {argv[1]};
    o.out = argv[2];
    o.config.epochs = 1;
    o.threads = 1;
    o.progress = false;
    const int nudged = std::atoi(argv[3]);
    o.on_batch = [&](int epoch, size_t batch, double, train::Model& model) {
      if (job.rank == nudged && epoch == 1 && batch == 0) model.parameters().front()->value[0] += 1e-3f;
    };
    train::train(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rank %d of %d: %s\n", job.rank, job.size, e.what());
    mpi::abort_job(1);
  }
  mpi::finish();
  return 0;
}
