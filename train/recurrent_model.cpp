#include "train/recurrent_model.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "generator/random.hpp"
#include "train/nn/chunks.hpp"
#include "train/nn/concat.hpp"
#include "train/nn/init.hpp"
#include "train/nn/softmax.hpp"
#include "train/nn/zeroed.hpp"

namespace raygate::train {

namespace {
const RecurrentConfig& validated(const RecurrentConfig& c) {
  c.validate();
  return c;
}

// The same encoder as Network<T>'s GA (the authors' module shares it). Each episode's
// instruction through the GRU on its own: sharing repeats would change the sums' order.
EncoderShape encoder_shape(const RecurrentConfig& c) {
  return {c.height, c.width, c.vocabulary, c.embedding, c.hidden, true, false};
}

using nn::zeroed;
}  // namespace

void RecurrentConfig::validate() const {
  if (vocabulary < 1 || embedding < 1 || hidden < 1 || linear < 1 || lstm < 1 || time_embedding < 1 || actions < 1)
    throw std::runtime_error(
        "recurrent model sizes (vocabulary, embedding, hidden, linear, lstm, time_embedding, actions) must be positive");
  if (max_steps < 0) throw std::runtime_error("max_steps " + std::to_string(max_steps) + " is negative");
  // The three convs need at least 44x44 input (8/4 -> 10, 4/2 -> 4, 4/2 -> 1).
  if (height < 44 || width < 44)
    throw std::runtime_error("image " + std::to_string(height) + "x" + std::to_string(width) +
                             " is too small for the network (at least 44x44)");
}

std::string RecurrentConfig::to_json() const {
  std::ostringstream s;
  s << "{\"model\": \"ga-lstm\", \"height\": " << height << ", \"width\": " << width << ", \"vocabulary\": " << vocabulary
    << ", \"embedding\": " << embedding << ", \"hidden\": " << hidden << ", \"linear\": " << linear
    << ", \"lstm\": " << lstm << ", \"time_embedding\": " << time_embedding << ", \"max_steps\": " << max_steps
    << ", \"actions\": " << actions << "}";
  return s.str();
}

template <class T>
RecurrentNetwork<T>::RecurrentNetwork(const RecurrentConfig& config, uint64_t seed)
    : config_(validated(config)),
      encoder_(encoder_shape(config)),
      time_emb_("time_emb_layer", config.max_steps + 1, config.time_embedding),
      linear_("linear", encoder_.output_size(), config.linear, true),
      lstm_("lstm", config.linear, config.lstm),
      actor_("actor_linear", config.lstm + config.time_embedding, config.actions, false) {
  initialise(seed);
}

// The authors' module registers conv1..3, embedding, gru, attn_linear, time_emb_layer,
// linear, lstm, (critic_linear), actor_linear: its state_dict order.
template <class T>
std::vector<nn::Parameter<T>*> RecurrentNetwork<T>::parameters() {
  auto p = encoder_.parameters();
  for (auto* q : {&time_emb_.weight, &linear_.weight, &linear_.bias, &lstm_.weight_ih, &lstm_.weight_hh,
                  &lstm_.bias_ih, &lstm_.bias_hh, &actor_.weight, &actor_.bias})
    p.push_back(q);
  return p;
}

template <class T>
std::vector<const nn::Parameter<T>*> RecurrentNetwork<T>::parameters() const {
  auto p = const_cast<RecurrentNetwork<T>*>(this)->parameters();
  return {p.begin(), p.end()};
}

template <class T>
nn::Parameter<T>& RecurrentNetwork<T>::parameter(const std::string& name) {
  for (auto* p : parameters())
    if (p->name == name) return *p;
  throw std::runtime_error("the ga-lstm model has no parameter '" + name + "'");
}

template <class T>
size_t RecurrentNetwork<T>::parameter_count() const {
  size_t n = 0;
  for (const auto* p : parameters()) n += p->size();
  return n;
}

template <class T>
int RecurrentNetwork<T>::feature_size() const { return encoder_.feature_size(); }

// PyTorch's defaults (not the authors' A3C initialisation, which was tuned for RL), in
// state_dict order.
template <class T>
void RecurrentNetwork<T>::initialise(uint64_t seed) {
  Random rng(seed);
  encoder_.initialise(rng);
  nn::init_normal(time_emb_.weight, rng);
  nn::init_linear(linear_, rng);
  const double lstm_bound = 1.0 / std::sqrt(static_cast<double>(config_.lstm));
  for (auto* p : {&lstm_.weight_ih, &lstm_.weight_hh, &lstm_.bias_ih, &lstm_.bias_hh}) nn::init_uniform(*p, lstm_bound, rng);
  nn::init_linear(actor_, rng);
  zero_grad();
}

template <class T>
void RecurrentNetwork<T>::zero_grad() {
  const auto p = parameters();
  nn::for_each_chunk(p, [&](size_t i, long start, long len) { std::fill_n(p[i]->grad.data() + start, len, T(0)); });
}

template <class T>
void RecurrentNetwork<T>::arrange(const std::vector<int>& lengths, const std::vector<int>& first) {
  const int E = static_cast<int>(lengths.size());
  lengths_ = lengths;
  offset_.resize(E);
  int rows = 0;
  for (int e = 0; e < E; ++e) {
    if (lengths[e] < 1) throw std::runtime_error("episode " + std::to_string(e) + " has no steps");
    if (first[e] < 0 || first[e] + lengths[e] - 1 > config_.max_steps)
      throw std::runtime_error("episode " + std::to_string(e) + " reaches step " + std::to_string(first[e] + lengths[e] - 1) +
                               ", past the time embedding's last index " + std::to_string(config_.max_steps));
    offset_[e] = rows;
    rows += lengths[e];
  }
  rows_ = rows;
  time_.resize(rows);
  episode_of_.resize(rows);
  for (int e = 0; e < E; ++e)
    for (int t = 0; t < lengths[e]; ++t) {
      time_[offset_[e] + t] = first[e] + t;
      episode_of_[offset_[e] + t] = e;
    }
  order_.resize(E);
  std::iota(order_.begin(), order_.end(), 0);
  std::stable_sort(order_.begin(), order_.end(), [&](int a, int b) { return lengths[a] > lengths[b]; });
  block_.clear();
  running_.clear();
  step_row_.clear();
  for (int t = 0;; ++t) {
    int n = 0;
    while (n < E && lengths[order_[n]] > t) ++n;
    if (n == 0) break;
    block_.push_back(static_cast<int>(step_row_.size()));
    running_.push_back(n);
    for (int i = 0; i < n; ++i) step_row_.push_back(offset_[order_[i]] + t);
  }
}

template <class T>
void RecurrentNetwork<T>::forward(const T* frames, const std::vector<std::vector<int>>& instructions,
                                  const std::vector<int>& lengths, FrameLayout layout) {
  if (lengths.size() != instructions.size())
    throw std::runtime_error(std::to_string(lengths.size()) + " episode lengths for " + std::to_string(instructions.size()) +
                             " episodes");
  run(frames, instructions, lengths, std::vector<int>(lengths.size(), 0), nullptr, nullptr, layout);
  trainable_ = true;
}

template <class T>
void RecurrentNetwork<T>::act(const T* frames, const std::vector<std::vector<int>>& instructions,
                              std::vector<RecurrentState<T>>& states, FrameLayout layout) {
  const size_t E = instructions.size(), L = static_cast<size_t>(config_.lstm);
  if (states.size() != E)
    throw std::runtime_error(std::to_string(states.size()) + " episode states for " + std::to_string(E) + " episodes");
  std::vector<int> first(E);
  std::vector<T> h0(E * L, T(0)), c0(E * L, T(0));
  for (size_t e = 0; e < E; ++e) {
    const auto& s = states[e];
    first[e] = s.step;
    if (s.h.empty() != s.c.empty() || (!s.h.empty() && (s.h.size() != L || s.c.size() != L)))
      throw std::runtime_error("episode " + std::to_string(e) + "'s state is not two vectors of " + std::to_string(L));
    if (!s.h.empty()) {
      std::copy(s.h.begin(), s.h.end(), h0.begin() + e * L);
      std::copy(s.c.begin(), s.c.end(), c0.begin() + e * L);
    }
  }
  trainable_ = false;
  run(frames, instructions, std::vector<int>(E, 1), first, h0.data(), c0.data(), layout);
  for (size_t k = 0; k < E; ++k) {  // one step each: step-major row k is episode step_row_[k]
    auto& s = states[step_row_[k]];
    s.h.assign(hs_.begin() + k * L, hs_.begin() + (k + 1) * L);
    s.c.assign(cs_.begin() + k * L, cs_.begin() + (k + 1) * L);
    ++s.step;
  }
}

template <class T>
void RecurrentNetwork<T>::run(const T* frames, const std::vector<std::vector<int>>& instructions,
                              const std::vector<int>& lengths, const std::vector<int>& first, const T* h0, const T* c0,
                              FrameLayout layout) {
  const int E = static_cast<int>(instructions.size());
  if (E < 1) throw std::runtime_error("forward of no episodes");
  if (!frames) throw std::runtime_error("forward without frames");
  trainable_ = false;  // until this pass has succeeded
  arrange(lengths, first);
  episodes_ = E;
  for (int e = 0; e < E; ++e)
    if (instructions[e].empty()) throw std::runtime_error("episode " + std::to_string(e) + " has an empty instruction");
  const int N = rows_;
  const size_t Ns = static_cast<size_t>(N);
  // One frame per row; each episode's gates on every one of its steps.
  encoder_.forward(frames, N, layout, instructions, {}, episode_of_);
  const int X = config_.linear, L = config_.lstm, D = config_.time_embedding;
  x_rows_.resize(Ns * X);
  linear_.forward(encoder_.output(), x_rows_.data(), N);

  // The LSTM, one step of every running episode at a time, in step-major rows.
  xs_.resize(Ns * X);
  for (int k = 0; k < N; ++k) std::copy_n(x_rows_.data() + static_cast<size_t>(step_row_[k]) * X, X, xs_.data() + static_cast<size_t>(k) * X);
  hs_.resize(Ns * L);
  cs_.resize(Ns * L);
  cache_.resize(lstm_.cache_size(N));
  h0s_.clear();
  c0s_.clear();
  if (h0) {  // the initial states in the first step's order (longest episode first)
    h0s_.resize(static_cast<size_t>(E) * L);
    c0s_.resize(static_cast<size_t>(E) * L);
    for (int i = 0; i < E; ++i) {
      std::copy_n(h0 + static_cast<size_t>(order_[i]) * L, L, h0s_.data() + static_cast<size_t>(i) * L);
      std::copy_n(c0 + static_cast<size_t>(order_[i]) * L, L, c0s_.data() + static_cast<size_t>(i) * L);
    }
  }
  for (size_t t = 0; t < block_.size(); ++t) {
    const size_t k = block_[t], prev = t ? block_[t - 1] : 0;
    const T* h = t ? hs_.data() + prev * L : h0 ? h0s_.data() : nullptr;
    const T* c = t ? cs_.data() + prev * L : c0 ? c0s_.data() : nullptr;
    lstm_.forward(xs_.data() + k * X, h, c, hs_.data() + k * L, cs_.data() + k * L, cache_.data() + lstm_.cache_size(k),
                  running_[t]);
  }

  // Head: [h, time_emb_layer(t)] -> actor_linear, episode-major again.
  h_rows_.resize(Ns * L);
  for (int k = 0; k < N; ++k) std::copy_n(hs_.data() + static_cast<size_t>(k) * L, L, h_rows_.data() + static_cast<size_t>(step_row_[k]) * L);
  time_rows_.resize(Ns * D);
  time_emb_.forward(time_.data(), N, time_rows_.data());
  head_.resize(Ns * (L + D));
  nn::Concat::forward(h_rows_.data(), L, time_rows_.data(), D, head_.data(), N);
  logits_.resize(Ns * config_.actions);
  probabilities_.resize(Ns * config_.actions);
  actor_.forward(head_.data(), logits_.data(), N);
  nn::Softmax::forward(logits_.data(), probabilities_.data(), N, config_.actions);
}

template <class T>
double RecurrentNetwork<T>::backward(const int* actions, LossKind loss) {
  if (!trainable_) throw std::runtime_error("backward needs a forward over whole episodes first");
  const size_t n = static_cast<size_t>(rows_) * config_.actions;
  d_logits_.assign(n, T(0));
  double value;
  if (loss == LossKind::huber) {
    d_probabilities_.resize(n);
    value = huber_loss(probabilities_.data(), actions, rows_, config_.actions, d_probabilities_.data());
    nn::Softmax::backward(probabilities_.data(), d_probabilities_.data(), d_logits_.data(), rows_, config_.actions);
  } else {
    value = cross_entropy_loss(logits_.data(), actions, rows_, config_.actions, d_logits_.data());
  }
  backward_logits(d_logits_.data());
  return value;
}

template <class T>
void RecurrentNetwork<T>::backward_logits(const T* d_logits) {
  if (!trainable_) throw std::runtime_error("backward needs a forward over whole episodes first");
  const int N = rows_, E = episodes_, X = config_.linear, L = config_.lstm, D = config_.time_embedding;
  const size_t Ns = static_cast<size_t>(N);

  // Head.
  zeroed(d_head_, Ns * (L + D));
  actor_.backward(head_.data(), logits_.data(), d_logits, d_head_.data(), N);
  zeroed(d_h_rows_, Ns * L);
  zeroed(d_time_rows_, Ns * D);
  nn::Concat::backward(d_head_.data(), d_h_rows_.data(), L, d_time_rows_.data(), D, N);
  time_emb_.backward(time_.data(), N, d_time_rows_.data());

  // Back through time: at step t the running episodes' dL/dh is their own step's plus what
  // step t + 1 carried back; dL/dc only what was carried. Carries of an episode that ended
  // at step t start at zero (its rows are past the next step's running prefix).
  d_hs_.resize(Ns * L);
  for (int k = 0; k < N; ++k) std::copy_n(d_h_rows_.data() + static_cast<size_t>(step_row_[k]) * L, L, d_hs_.data() + static_cast<size_t>(k) * L);
  zeroed(d_xs_, Ns * X);
  const size_t EL = static_cast<size_t>(E) * L;
  zeroed(carry_h_, EL);
  zeroed(carry_c_, EL);
  for (int t = static_cast<int>(block_.size()) - 1; t >= 0; --t) {
    const size_t k = block_[t], n = running_[t], prev = t ? block_[t - 1] : 0;
    T* dh = d_hs_.data() + k * L;  // this step's rows: add the carry in place
    for (size_t j = 0; j < n * L; ++j) dh[j] += carry_h_[j];
    zeroed(next_h_, EL);
    zeroed(next_c_, EL);
    lstm_.backward(xs_.data() + k * X, t ? hs_.data() + prev * L : nullptr, t ? cs_.data() + prev * L : nullptr,
                   cache_.data() + lstm_.cache_size(k), dh, carry_c_.data(), d_xs_.data() + k * X,
                   t ? next_h_.data() : nullptr, t ? next_c_.data() : nullptr, static_cast<int>(n));
    std::swap(carry_h_, next_h_);
    std::swap(carry_c_, next_c_);
  }
  zeroed(d_x_rows_, Ns * X);
  for (int k = 0; k < N; ++k) std::copy_n(d_xs_.data() + static_cast<size_t>(k) * X, X, d_x_rows_.data() + static_cast<size_t>(step_row_[k]) * X);

  // Gated-Attention, the convolutions and the instruction GRU.
  zeroed(d_joined_, Ns * encoder_.output_size());
  linear_.backward(encoder_.output(), x_rows_.data(), d_x_rows_.data(), d_joined_.data(), N);
  encoder_.backward(d_joined_.data());
}

template class RecurrentNetwork<float>;
template class RecurrentNetwork<double>;

}  // namespace raygate::train
