#include "train/loss.hpp"

#include <cmath>
#include <stdexcept>

#include "base/error_text.hpp"

namespace raygate::train {

LossKind parse_loss_kind(const std::string& name) {
  if (name == "huber") return LossKind::huber;
  if (name == "cross-entropy" || name == "cross_entropy") return LossKind::cross_entropy;
  throw std::runtime_error("unknown loss " + quoted(name) + " (expected huber or cross-entropy)");
}

std::string loss_kind_name(LossKind kind) { return kind == LossKind::huber ? "huber" : "cross-entropy"; }

namespace {
void check(const int* actions, int batch, int classes) {
  if (batch < 1) throw std::runtime_error("loss of an empty batch");
  for (int b = 0; b < batch; ++b)
    if (actions[b] < 0 || actions[b] >= classes)
      throw std::runtime_error("action " + std::to_string(actions[b]) + " of sample " + std::to_string(b) +
                               " is outside [0, " + std::to_string(classes) + ")");
}
}  // namespace

template <class T>
double huber_loss(const T* probabilities, const int* actions, int batch, int classes, T* d_probabilities) {
  check(actions, batch, classes);
  const double scale = 1.0 / (static_cast<double>(batch) * classes);
  double sum = 0;
  for (int b = 0; b < batch; ++b)
    for (int c = 0; c < classes; ++c) {
      const size_t i = static_cast<size_t>(b) * classes + c;
      const double d = static_cast<double>(probabilities[i]) - (actions[b] == c ? 1.0 : 0.0);
      const double a = std::fabs(d);
      sum += a < 1.0 ? 0.5 * d * d : a - 0.5;
      d_probabilities[i] = static_cast<T>((a <= 1.0 ? d : (d > 0 ? 1.0 : -1.0)) * scale);
    }
  return sum * scale;
}

template <class T>
double cross_entropy_loss(const T* logits, const int* actions, int batch, int classes, T* d_logits) {
  check(actions, batch, classes);
  double sum = 0;
  for (int b = 0; b < batch; ++b) {
    const T* x = logits + static_cast<size_t>(b) * classes;
    double top = x[0];
    for (int c = 1; c < classes; ++c) top = std::max(top, static_cast<double>(x[c]));
    double z = 0;
    for (int c = 0; c < classes; ++c) z += std::exp(x[c] - top);
    const double log_z = top + std::log(z);
    sum += log_z - x[actions[b]];
    for (int c = 0; c < classes; ++c)
      d_logits[static_cast<size_t>(b) * classes + c] =
          static_cast<T>((std::exp(x[c] - log_z) - (actions[b] == c ? 1.0 : 0.0)) / batch);
  }
  return sum / batch;
}

template double huber_loss<float>(const float*, const int*, int, int, float*);
template double huber_loss<double>(const double*, const int*, int, int, double*);
template double cross_entropy_loss<float>(const float*, const int*, int, int, float*);
template double cross_entropy_loss<double>(const double*, const int*, int, int, double*);

}  // namespace raygate::train
