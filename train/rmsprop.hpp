#pragma once
// RMSProp with PyTorch's semantics (torch.optim.RMSprop), per element of each parameter:
//   g  = grad + weight_decay * param
//   square_avg = alpha * square_avg + (1 - alpha) * g^2
//   centered:  grad_avg = alpha * grad_avg + (1 - alpha) * g;  avg = sqrt(square_avg - grad_avg^2) + eps
//   otherwise: avg = sqrt(square_avg) + eps                     (eps outside the square root)
//   momentum > 0: buf = momentum * buf + g / avg;  param -= lr * buf
//   otherwise:    param -= lr * g / avg
// State buffers start at zero; their kinds are named as in PyTorch's state: "square_avg",
// "momentum_buffer" (momentum > 0) and "grad_avg" (centered), one per parameter.
#include <cstdint>
#include <string>
#include <vector>

#include "train/nn/parameter.hpp"

namespace raygate::train {

struct RMSPropOptions {
  double lr = 1e-3;
  double alpha = 0.99;
  double eps = 1e-8;
  double weight_decay = 0;
  double momentum = 0;
  bool centered = false;
  // Throws naming the bad option (NaN, negative, alpha outside [0, 1), ...).
  void validate() const;
  std::string to_json() const;
};

template <class T>
class RMSProp {
 public:
  // The parameters are held by pointer: they must outlive the optimiser.
  RMSProp(std::vector<nn::Parameter<T>*> parameters, const RMSPropOptions& options);

  // One update of every parameter from its current gradient (grads are left as they are).
  void step();
  int64_t steps() const { return steps_; }
  void set_steps(int64_t steps) { steps_ = steps; }  // when restoring a checkpoint
  const RMSPropOptions& options() const { return options_; }
  void set_lr(double lr);

  // The state kinds in use, e.g. {"square_avg"} or {"square_avg", "momentum_buffer", "grad_avg"}.
  std::vector<std::string> state_kinds() const;
  // The buffer of one kind for parameter i (same size and order as that parameter's value);
  // throws for a kind not in use.
  std::vector<T>& state(const std::string& kind, size_t i);
  const std::vector<T>& state(const std::string& kind, size_t i) const {
    return const_cast<RMSProp*>(this)->state(kind, i);
  }
  const std::vector<nn::Parameter<T>*>& parameters() const { return parameters_; }

 private:
  std::vector<nn::Parameter<T>*> parameters_;
  RMSPropOptions options_;
  int64_t steps_ = 0;
  std::vector<std::vector<T>> square_avg_, momentum_buffer_, grad_avg_;
};

}  // namespace raygate::train
