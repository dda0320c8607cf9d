#include "train/rmsprop.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Eigen/Core>

#include "train/nn/chunks.hpp"

namespace raygate::train {

void RMSPropOptions::validate() const {
  auto bad = [](const char* what, double v) {
    std::ostringstream s;
    s << "RMSProp " << what << " " << v << " is invalid";
    return std::runtime_error(s.str());
  };
  if (!std::isfinite(lr) || lr < 0) throw bad("learning rate", lr);
  if (!std::isfinite(alpha) || alpha < 0 || alpha >= 1) throw bad("alpha (must be in [0, 1))", alpha);
  if (!std::isfinite(eps) || eps < 0) throw bad("eps", eps);
  if (!std::isfinite(weight_decay) || weight_decay < 0) throw bad("weight decay", weight_decay);
  if (!std::isfinite(momentum) || momentum < 0) throw bad("momentum", momentum);
}

std::string RMSPropOptions::to_json() const {
  std::ostringstream s;
  s.precision(17);
  s << "{\"lr\": " << lr << ", \"alpha\": " << alpha << ", \"eps\": " << eps << ", \"weight_decay\": " << weight_decay
    << ", \"momentum\": " << momentum << ", \"centered\": " << (centered ? "true" : "false") << "}";
  return s.str();
}

template <class T>
RMSProp<T>::RMSProp(std::vector<nn::Parameter<T>*> parameters, const RMSPropOptions& options)
    : parameters_(std::move(parameters)), options_(options) {
  options_.validate();
  for (auto* p : parameters_) {
    square_avg_.emplace_back(p->size(), T(0));
    if (options_.momentum > 0) momentum_buffer_.emplace_back(p->size(), T(0));
    if (options_.centered) grad_avg_.emplace_back(p->size(), T(0));
  }
}

template <class T>
void RMSProp<T>::set_lr(double lr) {
  RMSPropOptions o = options_;
  o.lr = lr;
  o.validate();
  options_ = o;
}

template <class T>
void RMSProp<T>::step() {
  using Array = Eigen::Array<T, Eigen::Dynamic, 1>;
  using Map = Eigen::Map<Array>;
  const T alpha = T(options_.alpha), rest = T(1 - options_.alpha), eps = T(options_.eps), lr = T(options_.lr);
  const T wd = T(options_.weight_decay), mom = T(options_.momentum);
  nn::for_each_chunk(parameters_, [&](size_t i, long start, long len) {
    nn::Parameter<T>& p = *parameters_[i];
    Map param(p.value.data() + start, len);
    Array g = Map(p.grad.data() + start, len);
    if (wd != T(0)) g += wd * param;
    Map sq(square_avg_[i].data() + start, len);
    sq = sq * alpha + rest * g * g;
    Array avg;
    if (options_.centered) {
      Map ga(grad_avg_[i].data() + start, len);
      ga = ga * alpha + rest * g;
      avg = (sq - ga * ga).sqrt() + eps;
    } else {
      avg = sq.sqrt() + eps;
    }
    if (mom > T(0)) {
      Map buf(momentum_buffer_[i].data() + start, len);
      buf = buf * mom + g / avg;
      param -= lr * buf;
    } else {
      param -= lr * (g / avg);
    }
  });
  ++steps_;
}

template <class T>
std::vector<std::string> RMSProp<T>::state_kinds() const {
  std::vector<std::string> kinds{"square_avg"};
  if (options_.momentum > 0) kinds.push_back("momentum_buffer");
  if (options_.centered) kinds.push_back("grad_avg");
  return kinds;
}

template <class T>
std::vector<T>& RMSProp<T>::state(const std::string& kind, size_t i) {
  std::vector<std::vector<T>>* buffers = nullptr;
  if (kind == "square_avg") buffers = &square_avg_;
  else if (kind == "momentum_buffer" && options_.momentum > 0) buffers = &momentum_buffer_;
  else if (kind == "grad_avg" && options_.centered) buffers = &grad_avg_;
  if (!buffers) throw std::runtime_error("RMSProp has no state '" + kind + "' with these options");
  if (i >= buffers->size()) throw std::runtime_error("RMSProp state index " + std::to_string(i) + " out of range");
  return (*buffers)[i];
}

template class RMSProp<float>;
template class RMSProp<double>;

}  // namespace raygate::train
