#include "train/model.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include <omp.h>

#include "generator/random.hpp"
#include "train/nn/chunks.hpp"
#include "train/nn/concat.hpp"
#include "train/nn/flatten.hpp"
#include "train/nn/gated_attention.hpp"
#include "train/nn/init.hpp"
#include "train/nn/sigmoid.hpp"
#include "train/nn/softmax.hpp"
#include "train/nn/threads.hpp"

namespace raygate::train {

namespace {
constexpr int kAttention = 64;  // GA gates = conv3's channels

nn::Conv2dShape conv_shape_of(const ModelConfig& c, int i) {
  nn::Conv2dShape s1{3, 128, 8, 4, c.height, c.width};
  if (i == 0) return s1;
  nn::Conv2dShape s2{128, 64, 4, 2, s1.out_height(), s1.out_width()};
  if (i == 1) return s2;
  return nn::Conv2dShape{64, kAttention, 4, 2, s2.out_height(), s2.out_width()};
}

int feature_size_of(const ModelConfig& c) {
  const auto s = conv_shape_of(c, 2);
  return s.out_channels * s.positions();
}

// What the GA product or the Concat join gives fc.
int head_size_of(const ModelConfig& c) {
  return feature_size_of(c) + (c.kind == ModelKind::concat ? c.hidden : 0);
}

const ModelConfig& validated(const ModelConfig& c) {
  c.validate();
  return c;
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
      conv1_("conv1", conv_shape_of(config, 0), true),
      conv2_("conv2", conv_shape_of(config, 1), true),
      conv3_("conv3", conv_shape_of(config, 2), true),
      embedding_("embedding", config.vocabulary, config.embedding),
      gru_("gru", config.embedding, config.hidden),
      attention_("attention", config.hidden, kAttention, false),
      fc_("fc", head_size_of(config), config.fc, true),
      policy_("policy", config.fc, config.actions, false) {
  initialise(seed);
}

template <class T>
std::vector<nn::Parameter<T>*> Network<T>::parameters() {
  std::vector<nn::Parameter<T>*> p{&conv1_.weight, &conv1_.bias, &conv2_.weight, &conv2_.bias,
                                   &conv3_.weight, &conv3_.bias, &embedding_.weight,
                                   &gru_.weight_ih, &gru_.weight_hh, &gru_.bias_ih, &gru_.bias_hh};
  if (config_.kind == ModelKind::gated_attention) {
    p.push_back(&attention_.weight);
    p.push_back(&attention_.bias);
  }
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
  return (i == 0 ? conv1_ : i == 1 ? conv2_ : conv3_).shape();
}

template <class T>
int Network<T>::feature_size() const { return feature_size_of(config_); }

template <class T>
void Network<T>::initialise(uint64_t seed) {
  Random rng(seed);
  for (auto* conv : {&conv1_, &conv2_, &conv3_}) {
    const double bound = 1.0 / std::sqrt(static_cast<double>(conv->shape().patch()));
    nn::init_uniform(conv->weight, bound, rng);
    nn::init_uniform(conv->bias, bound, rng);
  }
  nn::init_normal(embedding_.weight, rng);
  const double gru_bound = 1.0 / std::sqrt(static_cast<double>(config_.hidden));
  for (auto* p : {&gru_.weight_ih, &gru_.weight_hh, &gru_.bias_ih, &gru_.bias_hh}) nn::init_uniform(*p, gru_bound, rng);
  std::vector<nn::Linear<T>*> linears{&fc_, &policy_};
  if (config_.kind == ModelKind::gated_attention) linears.insert(linears.begin(), &attention_);
  for (auto* l : linears) {
    const double bound = 1.0 / std::sqrt(static_cast<double>(l->in()));
    nn::init_uniform(l->weight, bound, rng);
    nn::init_uniform(l->bias, bound, rng);
  }
  zero_grad();
}

template <class T>
std::vector<LayerSummary> Network<T>::summary() const {
  std::vector<LayerSummary> rows;
  rows.push_back({"input", shape_text({3, config_.height, config_.width}), {}});
  const nn::Conv2d<T>* convs[] = {&conv1_, &conv2_, &conv3_};
  for (int i = 0; i < 3; ++i) {
    const auto& s = convs[i]->shape();
    rows.push_back({"conv" + std::to_string(i + 1) + " " + std::to_string(s.out_channels) + " " + std::to_string(s.kernel) +
                        "x" + std::to_string(s.kernel) + "/" + std::to_string(s.stride) + " +ReLU",
                    shape_text({s.out_channels, s.out_height(), s.out_width()}),
                    {convs[i]->weight.name, convs[i]->bias.name}});
  }
  rows.push_back({"flatten C,H,W", shape_text({feature_size()}), {}});
  rows.push_back({"embedding", "Lx" + std::to_string(config_.embedding), {embedding_.weight.name}});
  rows.push_back({"gru (last state)", shape_text({config_.hidden}),
                  {gru_.weight_ih.name, gru_.weight_hh.name, gru_.bias_ih.name, gru_.bias_hh.name}});
  if (config_.kind == ModelKind::gated_attention) {
    rows.push_back({"attention Linear+sigmoid", shape_text({kAttention}), {attention_.weight.name, attention_.bias.name}});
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
  return config_.kind == ModelKind::gated_attention ? attention_gates_.data() : nullptr;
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
void Network<T>::reserve(int frames, int batch) {
  if (frames > frame_capacity_) {
    const size_t F = static_cast<size_t>(frames);
    frames_hwc_.resize(F * conv1_.shape().in_size());
    a1_.resize(F * conv1_.shape().out_size());
    a2_.resize(F * conv2_.shape().out_size());
    a3_.resize(F * conv3_.shape().out_size());
    frame_capacity_ = frames;
  }
  if (batch <= capacity_) return;
  const size_t B = static_cast<size_t>(batch);
  features_.resize(B * feature_size());
  attention_logits_.resize(B * kAttention);
  attention_gates_.resize(B * kAttention);
  joined_.resize(B * fc_.in());
  hidden_.resize(B * config_.fc);
  logits_.resize(B * config_.actions);
  probabilities_.resize(B * config_.actions);
  instruction_.resize(B * config_.hidden);
  capacity_ = batch;
}

template <class T>
void Network<T>::encode_instructions(const std::vector<std::vector<int>>& instructions) {
  // Only a few distinct instructions (70 in all) appear in a batch: encode each once.
  // The distinct ones go to the GRU together, their words one after another.
  std::map<std::vector<int>, int> index;
  tokens_.clear();
  lengths_.clear();
  last_.clear();
  sample_instruction_.resize(instructions.size());
  for (size_t b = 0; b < instructions.size(); ++b) {
    const auto& words = instructions[b];
    if (words.empty()) throw std::runtime_error("sample " + std::to_string(b) + " has an empty instruction");
    auto [it, fresh] = index.emplace(words, static_cast<int>(lengths_.size()));
    if (fresh) {
      tokens_.insert(tokens_.end(), words.begin(), words.end());
      lengths_.push_back(static_cast<int>(words.size()));
      last_.push_back(static_cast<int>(tokens_.size()) - 1);
    }
    sample_instruction_[b] = it->second;
  }
  const int N = static_cast<int>(tokens_.size()), E = config_.embedding, H = config_.hidden;
  words_.resize(static_cast<size_t>(N) * E);
  states_.resize(static_cast<size_t>(N) * H);
  caches_.resize(gru_.cache_size(N));
  embedding_.forward(tokens_.data(), N, words_.data());
  gru_.forward(words_.data(), lengths_, states_.data(), caches_.data());
  for (size_t b = 0; b < instructions.size(); ++b) {
    const auto s = states_.begin() + static_cast<size_t>(last_[sample_instruction_[b]]) * H;
    std::copy(s, s + H, instruction_.begin() + b * H);  // the last state
  }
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
  reserve(F, B);
  batch_ = B;
  frames_ = F;
  frame_of_ = frame_of;
  encode_instructions(instructions);  // first: an unknown word fails before the heavy work

  const int Hh = config_.height, Ww = config_.width, HW = Hh * Ww;
  if (layout == FrameLayout::chw) {
    T* dst = frames_hwc_.data();
#pragma omp parallel for schedule(static)
    for (int b = 0; b < F; ++b)
      for (int p = 0; p < HW; ++p)
        for (int c = 0; c < 3; ++c)
          dst[(static_cast<size_t>(b) * HW + p) * 3 + c] = frames[(static_cast<size_t>(b) * 3 + c) * HW + p];
    input_ = dst;
  } else {
    input_ = frames;
  }
  conv1_.forward(input_, a1_.data(), F);
  conv2_.forward(a1_.data(), a2_.data(), F);
  conv3_.forward(a2_.data(), a3_.data(), F);
  const int P3 = conv3_.shape().positions(), C3 = conv3_.shape().out_channels, N = feature_size();
  if (frame_of_.empty()) {
    nn::Flatten::forward(a3_.data(), features_.data(), B, P3, C3);
  } else {  // each sample gets a copy of its frame's features
    frame_features_.resize(static_cast<size_t>(F) * N);
    nn::Flatten::forward(a3_.data(), frame_features_.data(), F, P3, C3);
    for (int b = 0; b < B; ++b)
      std::copy_n(frame_features_.data() + static_cast<size_t>(frame_of_[b]) * N, N,
                  features_.data() + static_cast<size_t>(b) * N);
  }

  T* head = joined_.data();
  if (config_.kind == ModelKind::gated_attention) {
    attention_.forward(instruction_.data(), attention_logits_.data(), B);
    nn::Sigmoid::forward(attention_logits_.data(), attention_gates_.data(), static_cast<size_t>(B) * kAttention);
    nn::GatedAttention::forward(features_.data(), attention_gates_.data(), head, B, C3, P3);
  } else {
    nn::Concat::forward(features_.data(), N, instruction_.data(), config_.hidden, head, B);
  }
  fc_.forward(joined_.data(), hidden_.data(), B);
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

namespace {
template <class T>
void zeroed(std::vector<T>& v, size_t n) {
  v.resize(n);
  T* p = v.data();
  // Large buffers: clear in parallel (the conv1 output gradient is ~50 MB at batch 32).
#pragma omp parallel for schedule(static) if (n > (1u << 20))
  for (long i = 0; i < static_cast<long>(n); i += 4096) std::memset(p + i, 0, sizeof(T) * std::min<size_t>(4096, n - i));
}
}  // namespace

template <class T>
void Network<T>::backward_logits(const T* d_logits) {
  if (batch_ < 1) throw std::runtime_error("backward before forward");
  const int B = batch_, Fr = frames_;
  const size_t Bs = static_cast<size_t>(B), Fs = static_cast<size_t>(Fr);
  zeroed(d_hidden_, Bs * config_.fc);
  zeroed(d_joined_, Bs * fc_.in());
  zeroed(d_features_, Bs * feature_size());
  zeroed(d_instruction_, Bs * config_.hidden);
  zeroed(d_a3_, Fs * conv3_.shape().out_size());
  zeroed(d_a2_, Fs * conv2_.shape().out_size());
  zeroed(d_a1_, Fs * conv1_.shape().out_size());

  policy_.backward(hidden_.data(), logits_.data(), d_logits, d_hidden_.data(), B);
  fc_.backward(joined_.data(), hidden_.data(), d_hidden_.data(), d_joined_.data(), B);
  const int P3 = conv3_.shape().positions(), C3 = conv3_.shape().out_channels, F = feature_size();
  const T* d_head = d_joined_.data();
  if (config_.kind == ModelKind::gated_attention) {
    zeroed(d_gates_, Bs * kAttention);
    zeroed(d_attention_logits_, Bs * kAttention);
    nn::GatedAttention::backward(features_.data(), attention_gates_.data(), d_head, d_features_.data(),
                                 d_gates_.data(), B, C3, P3);
    nn::Sigmoid::backward(attention_gates_.data(), d_gates_.data(), d_attention_logits_.data(), Bs * kAttention);
    attention_.backward(instruction_.data(), attention_logits_.data(), d_attention_logits_.data(),
                        d_instruction_.data(), B);
  } else {
    nn::Concat::backward(d_head, d_features_.data(), F, d_instruction_.data(), config_.hidden, B);
  }
  if (frame_of_.empty()) {
    nn::Flatten::backward(d_features_.data(), d_a3_.data(), B, P3, C3);
  } else {  // a frame's gradient is the sum over the samples that show it
    zeroed(d_frame_features_, Fs * F);
    for (int b = 0; b < B; ++b) {
      const T* from = d_features_.data() + static_cast<size_t>(b) * F;
      T* to = d_frame_features_.data() + static_cast<size_t>(frame_of_[b]) * F;
      for (int j = 0; j < F; ++j) to[j] += from[j];
    }
    nn::Flatten::backward(d_frame_features_.data(), d_a3_.data(), Fr, P3, C3);
  }
  conv3_.backward(a2_.data(), a3_.data(), d_a3_.data(), d_a2_.data(), Fr);
  conv2_.backward(a1_.data(), a2_.data(), d_a2_.data(), d_a1_.data(), Fr);
  conv1_.backward(input_, a1_.data(), d_a1_.data(), nullptr, Fr);  // no gradient for the frames

  // The instruction gradients onto each distinct instruction's last state (in sample order),
  // then BPTT for all of them at once.
  const int N = static_cast<int>(tokens_.size()), E = config_.embedding, H = config_.hidden;
  d_states_.assign(static_cast<size_t>(N) * H, T(0));
  for (int b = 0; b < B; ++b) {
    T* last = d_states_.data() + static_cast<size_t>(last_[sample_instruction_[b]]) * H;
    for (int j = 0; j < H; ++j) last[j] += d_instruction_[static_cast<size_t>(b) * H + j];
  }
  d_words_.assign(static_cast<size_t>(N) * E, T(0));
  gru_.backward(words_.data(), lengths_, states_.data(), caches_.data(), d_states_.data(), d_words_.data());
  embedding_.backward(tokens_.data(), N, d_words_.data());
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
