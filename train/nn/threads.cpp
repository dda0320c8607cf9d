#include "train/nn/threads.hpp"

#include <algorithm>
#include <stdexcept>
#include <thread>
#include <string>

#include <Eigen/Core>
#include <omp.h>

#include "base/mpi_job.hpp"

namespace raygate::train::nn {

void set_threads(int threads) {
  if (threads < 1) throw std::runtime_error("thread count must be at least 1, got " + std::to_string(threads));
  omp_set_num_threads(threads);
  // Eigen's own GEMM threading synchronises inside every product and stalls when a core is
  // shared with other work; the layers split their products across threads themselves.
  Eigen::setNbThreads(1);
}

int threads() { return omp_get_max_threads(); }

int threads_for(int requested) {
  return requested > 0 ? requested : mpi::cores_per_rank(static_cast<int>(std::thread::hardware_concurrency()));
}

}  // namespace raygate::train::nn
