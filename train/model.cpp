#include "train/model.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "generator/random.hpp"
#include "train/nn/chunks.hpp"
#include "train/nn/init.hpp"
#include "train/nn/softmax.hpp"
#include "train/nn/zeroed.hpp"

namespace raygate::train {

namespace {
const ModelConfig& validated(const ModelConfig& c) {
  c.validate();
  return c;
}

EncoderShape encoder_shape(const ModelConfig& c) {
  return {c.height, c.width, c.vocabulary, c.embedding, c.hidden, c.kind == ModelKind::gated_attention, true};
}

std::string shape_text(std::initializer_list<int> dims) {
  std::string s;
  for (int d : dims) s += (s.empty() ? "" : "x") + std::to_string(d);
  return s;
}
}  // namespace

void ModelConfig::validate() const {
  if (is_recurrent(kind))
    throw std::runtime_error(model_kind_name(kind) + " is the recurrent network (train/recurrent_model.hpp), not a feed-forward one");
  if (vocabulary < 1 || embedding < 1 || hidden < 1 || fc < 1 || actions < 1)
    throw std::runtime_error("model sizes (vocabulary, embedding, hidden, fc, actions) must be positive");
  // The three convs need at least 44x44 input (8/4 -> 10, 4/2 -> 4, 4/2 -> 1).
  if (height < 44 || width < 44)
    throw std::runtime_error("image " + std::to_string(height) + "x" + std::to_string(width) +
                             " is too small for the network (at least 44x44)");
}

std::string ModelConfig::to_json() const {
  std::ostringstream s;
  s << "{\"model\": \"" << model_kind_name(kind) << "\", \"height\": " << height << ", \"width\": " << width
    << ", \"vocabulary\": " << vocabulary << ", \"embedding\": " << embedding << ", \"hidden\": " << hidden
    << ", \"fc\": " << fc << ", \"actions\": " << actions << "}";
  return s.str();
}

template <class T>
Network<T>::Network(const ModelConfig& config, uint64_t seed)
    : config_(validated(config)),
      encoder_(encoder_shape(config)),
      fc_("fc", encoder_.output_size(), config.fc, true),
      policy_("policy", config.fc, config.actions, false) {
  initialise(seed);
}

template <class T>
std::vector<nn::Parameter<T>*> Network<T>::parameters() {
  auto p = encoder_.parameters();
  for (auto* q : {&fc_.weight, &fc_.bias, &policy_.weight, &policy_.bias}) p.push_back(q);
  return p;
}

template <class T>
std::vector<const nn::Parameter<T>*> Network<T>::parameters() const {
  auto p = const_cast<Network<T>*>(this)->parameters();
  return {p.begin(), p.end()};
}

template <class T>
nn::Parameter<T>& Network<T>::parameter(const std::string& name) {
  for (auto* p : parameters())
    if (p->name == name) return *p;
  throw std::runtime_error("the " + model_kind_name(config_.kind) + " model has no parameter '" + name + "'");
}

template <class T>
size_t Network<T>::parameter_count() const {
  size_t n = 0;
  for (const auto* p : parameters()) n += p->size();
  return n;
}

template <class T>
const nn::Conv2dShape& Network<T>::conv_shape(int i) const {
  return encoder_.conv(i).shape();
}

template <class T>
int Network<T>::feature_size() const { return encoder_.feature_size(); }

template <class T>
void Network<T>::initialise(uint64_t seed) {
  Random rng(seed);  // one stream in state_dict order
  encoder_.initialise(rng);
  nn::init_linear(fc_, rng);
  nn::init_linear(policy_, rng);
  zero_grad();
}

template <class T>
std::vector<LayerSummary> Network<T>::summary() const {
  std::vector<LayerSummary> rows;
  rows.push_back({"input", shape_text({3, config_.height, config_.width}), {}});
  for (int i = 0; i < 3; ++i) {
    const auto& conv = encoder_.conv(i);
    const auto& s = conv.shape();
    rows.push_back({"conv" + std::to_string(i + 1) + " " + std::to_string(s.out_channels) + " " + std::to_string(s.kernel) +
                        "x" + std::to_string(s.kernel) + "/" + std::to_string(s.stride) + " +ReLU",
                    shape_text({s.out_channels, s.out_height(), s.out_width()}),
                    {conv.weight.name, conv.bias.name}});
  }
  rows.push_back({"flatten C,H,W", shape_text({feature_size()}), {}});
  const auto& gru = encoder_.gru();
  rows.push_back({"embedding", "Lx" + std::to_string(config_.embedding), {encoder_.embedding().weight.name}});
  rows.push_back({"gru (last state)", shape_text({config_.hidden}),
                  {gru.weight_ih.name, gru.weight_hh.name, gru.bias_ih.name, gru.bias_hh.name}});
  if (config_.kind == ModelKind::gated_attention) {
    const auto& attention = encoder_.attention();
    rows.push_back({"attention Linear+sigmoid", shape_text({GatedEncoder<T>::kGates}),
                    {attention.weight.name, attention.bias.name}});
    rows.push_back({"gated-attention product", shape_text({feature_size()}), {}});
  } else {
    rows.push_back({"concat", shape_text({feature_size() + config_.hidden}), {}});
  }
  rows.push_back({"fc Linear +ReLU", shape_text({config_.fc}), {fc_.weight.name, fc_.bias.name}});
  rows.push_back({"policy Linear", shape_text({config_.actions}), {policy_.weight.name, policy_.bias.name}});
  rows.push_back({"softmax", shape_text({config_.actions}), {}});
  return rows;
}

template <class T>
const T* Network<T>::attention() const {
  return config_.kind == ModelKind::gated_attention ? encoder_.gates() : nullptr;
}

template <class T>
void Network<T>::zero_grad() {
  // ~20 MB of gradients (fc's weight most of it): cleared on all threads.
  const auto p = parameters();
  nn::for_each_chunk(p, [&](size_t i, long start, long len) {
    std::fill_n(p[i]->grad.data() + start, len, T(0));
  });
}

template <class T>
void Network<T>::forward(const T* frames, const std::vector<std::vector<int>>& instructions, FrameLayout layout,
                         const std::vector<int>& frame_of) {
  const int B = static_cast<int>(instructions.size());
  if (B < 1) throw std::runtime_error("forward of an empty batch");
  if (!frames) throw std::runtime_error("forward without frames");
  int F = B;  // frames through the convolutions
  if (!frame_of.empty()) {
    if (static_cast<int>(frame_of.size()) != B)
      throw std::runtime_error("frame_of has " + std::to_string(frame_of.size()) + " entries for " +
                               std::to_string(B) + " samples");
    F = 0;
    for (int f : frame_of) {
      if (f < 0 || f >= B) throw std::runtime_error("frame_of names frame " + std::to_string(f));
      F = std::max(F, f + 1);
    }
  }
  for (int b = 0; b < B; ++b)
    if (instructions[b].empty()) throw std::runtime_error("sample " + std::to_string(b) + " has an empty instruction");
  batch_ = B;
  frames_ = F;
  encoder_.forward(frames, F, layout, instructions, frame_of, {});
  const size_t Bs = static_cast<size_t>(B);
  hidden_.resize(Bs * config_.fc);
  logits_.resize(Bs * config_.actions);
  probabilities_.resize(Bs * config_.actions);
  fc_.forward(encoder_.output(), hidden_.data(), B);
  policy_.forward(hidden_.data(), logits_.data(), B);
  nn::Softmax::forward(logits_.data(), probabilities_.data(), B, config_.actions);
}

template <class T>
double Network<T>::backward(const int* actions, LossKind loss) {
  if (batch_ < 1) throw std::runtime_error("backward before forward");
  const size_t n = static_cast<size_t>(batch_) * config_.actions;
  d_logits_.assign(n, T(0));
  double value;
  if (loss == LossKind::huber) {
    d_probabilities_.resize(n);
    value = huber_loss(probabilities_.data(), actions, batch_, config_.actions, d_probabilities_.data());
    nn::Softmax::backward(probabilities_.data(), d_probabilities_.data(), d_logits_.data(), batch_, config_.actions);
  } else {
    value = cross_entropy_loss(logits_.data(), actions, batch_, config_.actions, d_logits_.data());
  }
  backward_logits(d_logits_.data());
  return value;
}

template <class T>
void Network<T>::backward_logits(const T* d_logits) {
  if (batch_ < 1) throw std::runtime_error("backward before forward");
  const int B = batch_;
  const size_t Bs = static_cast<size_t>(B);
  nn::zeroed(d_hidden_, Bs * config_.fc);
  nn::zeroed(d_joined_, Bs * fc_.in());
  policy_.backward(hidden_.data(), logits_.data(), d_logits, d_hidden_.data(), B);
  fc_.backward(encoder_.output(), hidden_.data(), d_hidden_.data(), d_joined_.data(), B);
  encoder_.backward(d_joined_.data());
}

template class Network<float>;
template class Network<double>;

double train_step(Model& model, RMSProp<float>& optimiser, const float* frames,
                  const std::vector<std::vector<int>>& instructions, const int* actions, LossKind loss,
                  FrameLayout layout, const std::vector<int>& frame_of) {
  model.zero_grad();
  model.forward(frames, instructions, layout, frame_of);
  const double value = model.backward(actions, loss);
  if (!std::isfinite(value)) throw std::runtime_error("loss is " + std::to_string(value) + ": training diverged");
  optimiser.step();
  return value;
}

}  // namespace raygate::train
