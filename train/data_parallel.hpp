#pragma once
// Data-parallel training over the ranks of an MPI job (base/mpi_job.hpp), Horovod-style:
// every rank holds the whole model, computes the gradient of its piece of each batch, and
// the pieces' gradients are summed with one allreduce over one flat buffer in parameter
// order, so that every rank takes the same optimiser step. In a job of one process every
// call is a no-op and training is exactly the serial trainer's.
#include <cstdint>
#include <string>
#include <vector>

#include "train/nn/parameter.hpp"
#include "train/rmsprop.hpp"

namespace raygate::train {

class DataParallel {
 public:
  // The parameters of the network every rank trains, in the same order on every rank.
  explicit DataParallel(std::vector<nn::Parameter<float>*> parameters);

  bool active() const { return active_; }
  // Replaces each rank's gradient (the mean over its `samples` of the batch) by the whole
  // batch's mean over `whole_samples`: sum over ranks of gradient * samples / whole_samples.
  void sum_gradients(int samples, int whole_samples);
  // Sums per-rank counters (loss sums, correct answers) in place.
  void sum(std::vector<double>& values);
  // Throw on every rank, naming the ranks whose run differs from rank 0's: the options
  // (with the data's signature) before training, the weights and optimiser state (a
  // digest) after each epoch.
  void require_same_options(const std::string& options_json) const;
  void require_same_weights(const RMSProp<float>& optimiser, int epoch) const;
  double seconds() const { return seconds_; }  // summing, in sum_gradients and sum
  double wait_seconds() const { return wait_seconds_; }  // waiting for the slowest rank first

 private:
  std::vector<nn::Parameter<float>*> parameters_;
  bool active_;
  std::vector<float> flat_;
  double seconds_ = 0, wait_seconds_ = 0;
};

// FNV-1a over the bytes of every parameter value and optimiser state buffer.
uint64_t weights_digest(const RMSProp<float>& optimiser);

}  // namespace raygate::train
