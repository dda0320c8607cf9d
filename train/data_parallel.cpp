#include "train/data_parallel.hpp"

#include <chrono>
#include <stdexcept>

#include "base/fnv1a.hpp"
#include "base/mpi_job.hpp"

namespace raygate::train {
namespace {

using Clock = std::chrono::steady_clock;

}  // namespace

DataParallel::DataParallel(std::vector<nn::Parameter<float>*> parameters)
    : parameters_(std::move(parameters)), active_(mpi::job().parallel()) {
  if (!active_) return;
  size_t n = 0;
  for (const nn::Parameter<float>* p : parameters_) n += p->size();
  flat_.resize(n);
}

void DataParallel::sum_gradients(int samples, int whole_samples) {
  if (!active_) return;
  // Waiting for the slowest rank is counted apart from the sum itself.
  const auto waited = Clock::now();
  mpi::barrier();
  const auto t0 = Clock::now();
  wait_seconds_ += std::chrono::duration<double>(t0 - waited).count();
  const float weight = static_cast<float>(samples) / static_cast<float>(whole_samples);
  float* at = flat_.data();
  for (const nn::Parameter<float>* p : parameters_)
    for (float g : p->grad) *at++ = g * weight;
  mpi::sum(flat_.data(), flat_.size());
  at = flat_.data();
  for (nn::Parameter<float>* p : parameters_)
    for (float& g : p->grad) g = *at++;
  seconds_ += std::chrono::duration<double>(Clock::now() - t0).count();
}

void DataParallel::sum(std::vector<double>& values) {
  if (!active_) return;
  const auto t0 = Clock::now();
  mpi::sum(values);
  seconds_ += std::chrono::duration<double>(Clock::now() - t0).count();
}

// The ranks whose `value` differs from rank 0's, known to every rank: each stops the job
// itself, so that no rank goes on to write a checkpoint meanwhile.
std::string ranks_differing(uint64_t value) {
  std::vector<uint64_t> differs(static_cast<size_t>(mpi::job().size), 0);
  differs[static_cast<size_t>(mpi::job().rank)] = mpi::broadcast(value) != value;
  mpi::sum(differs);
  std::string ranks;
  for (size_t r = 0; r < differs.size(); ++r)
    if (differs[r]) ranks += (ranks.empty() ? "" : ", ") + std::to_string(r);
  if (ranks.find(',') != std::string::npos) return "ranks " + ranks;
  return ranks.empty() ? "" : "rank " + ranks;
}

void DataParallel::require_same_options(const std::string& options_json) const {
  if (!active_) return;
  const std::string ranks = ranks_differing(fnv1a(options_json.data(), options_json.size()));
  if (!ranks.empty())
    throw std::invalid_argument(ranks + " runs other training options or data than rank 0 (every rank must run "
                                "the same command on the same shards)");
}

void DataParallel::require_same_weights(const RMSProp<float>& optimiser, int epoch) const {
  if (!active_) return;
  const std::string ranks = ranks_differing(weights_digest(optimiser));
  if (!ranks.empty())
    throw std::runtime_error("the weights of " + ranks + " after epoch " + std::to_string(epoch) +
                             " differ from rank 0's (a fault on that machine?); the checkpoint keeps epoch " +
                             std::to_string(epoch - 1));
}

uint64_t weights_digest(const RMSProp<float>& optimiser) {
  uint64_t h = kFnv1aBasis;
  const auto& params = optimiser.parameters();
  for (const nn::Parameter<float>* p : params) h = fnv1a(p->value.data(), p->value.size() * sizeof(float), h);
  for (const std::string& kind : optimiser.state_kinds())
    for (size_t i = 0; i < params.size(); ++i) {
      const std::vector<float>& s = optimiser.state(kind, i);
      h = fnv1a(s.data(), s.size() * sizeof(float), h);
    }
  return h;
}

}  // namespace raygate::train
