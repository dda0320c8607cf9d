#include "train/gated_encoder.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>

#include "train/nn/concat.hpp"
#include "train/nn/flatten.hpp"
#include "train/nn/gated_attention.hpp"
#include "train/nn/init.hpp"
#include "train/nn/sigmoid.hpp"
#include "train/nn/zeroed.hpp"

namespace raygate::train {

namespace {
nn::Conv2dShape conv_shape_of(const EncoderShape& s, int i) {
  nn::Conv2dShape s1{3, 128, 8, 4, s.height, s.width};
  if (i == 0) return s1;
  nn::Conv2dShape s2{128, 64, 4, 2, s1.out_height(), s1.out_width()};
  if (i == 1) return s2;
  return nn::Conv2dShape{64, GatedEncoder<float>::kGates, 4, 2, s2.out_height(), s2.out_width()};
}
}  // namespace

template <class T>
GatedEncoder<T>::GatedEncoder(const EncoderShape& shape)
    : shape_(shape),
      conv1_("conv1", conv_shape_of(shape, 0), true),
      conv2_("conv2", conv_shape_of(shape, 1), true),
      conv3_("conv3", conv_shape_of(shape, 2), true),
      embedding_("embedding", shape.vocabulary, shape.embedding),
      gru_("gru", shape.embedding, shape.hidden),
      attention_("attention", shape.hidden, kGates, false) {}

template <class T>
void GatedEncoder<T>::initialise(Random& rng) {
  for (auto* conv : {&conv1_, &conv2_, &conv3_}) {
    const double bound = 1.0 / std::sqrt(static_cast<double>(conv->shape().patch()));
    nn::init_uniform(conv->weight, bound, rng);
    nn::init_uniform(conv->bias, bound, rng);
  }
  nn::init_normal(embedding_.weight, rng);
  const double gru_bound = 1.0 / std::sqrt(static_cast<double>(shape_.hidden));
  for (auto* p : {&gru_.weight_ih, &gru_.weight_hh, &gru_.bias_ih, &gru_.bias_hh}) nn::init_uniform(*p, gru_bound, rng);
  if (shape_.gated) nn::init_linear(attention_, rng);
}

template <class T>
std::vector<nn::Parameter<T>*> GatedEncoder<T>::parameters() {
  std::vector<nn::Parameter<T>*> p{&conv1_.weight, &conv1_.bias, &conv2_.weight, &conv2_.bias,
                                   &conv3_.weight, &conv3_.bias, &embedding_.weight,
                                   &gru_.weight_ih, &gru_.weight_hh, &gru_.bias_ih, &gru_.bias_hh};
  if (shape_.gated) {
    p.push_back(&attention_.weight);
    p.push_back(&attention_.bias);
  }
  return p;
}

template <class T>
const nn::Conv2d<T>& GatedEncoder<T>::conv(int i) const {
  return i == 0 ? conv1_ : i == 1 ? conv2_ : conv3_;
}

template <class T>
int GatedEncoder<T>::feature_size() const {
  return conv3_.shape().out_channels * conv3_.shape().positions();
}

template <class T>
int GatedEncoder<T>::output_size() const {
  return feature_size() + (shape_.gated ? 0 : shape_.hidden);
}

template <class T>
void GatedEncoder<T>::encode_instructions(const std::vector<std::vector<int>>& instructions) {
  // Only a few distinct instructions (70 in all) appear in a batch: with share_repeats each
  // is encoded once. The sequences go to the GRU together, their words one after another.
  std::map<std::vector<int>, int> index;
  tokens_.clear();
  lengths_.clear();
  last_.clear();
  sequence_of_.resize(instructions.size());
  for (size_t i = 0; i < instructions.size(); ++i) {
    const auto& words = instructions[i];
    if (words.empty()) throw std::runtime_error("instruction " + std::to_string(i) + " is empty");
    int sequence = static_cast<int>(lengths_.size());
    bool fresh = true;
    if (shape_.share_repeats) {
      const auto [it, inserted] = index.emplace(words, sequence);
      sequence = it->second;
      fresh = inserted;
    }
    if (fresh) {
      tokens_.insert(tokens_.end(), words.begin(), words.end());
      lengths_.push_back(static_cast<int>(words.size()));
      last_.push_back(static_cast<int>(tokens_.size()) - 1);
    }
    sequence_of_[i] = sequence;
  }
  const int N = static_cast<int>(tokens_.size()), E = shape_.embedding, H = shape_.hidden;
  words_.resize(static_cast<size_t>(N) * E);
  states_.resize(static_cast<size_t>(N) * H);
  caches_.resize(gru_.cache_size(N));
  embedding_.forward(tokens_.data(), N, words_.data());
  gru_.forward(words_.data(), lengths_, states_.data(), caches_.data());
  instruction_.resize(instructions.size() * H);
  for (size_t i = 0; i < instructions.size(); ++i)  // the last state
    std::copy_n(states_.begin() + static_cast<size_t>(last_[sequence_of_[i]]) * H, H, instruction_.begin() + i * H);
}

template <class T>
void GatedEncoder<T>::forward(const T* frames, int frames_count, FrameLayout layout,
                              const std::vector<std::vector<int>>& instructions, const std::vector<int>& frame_of,
                              const std::vector<int>& instruction_of) {
  const int F = frames_count, R = frame_of.empty() ? F : static_cast<int>(frame_of.size());
  const int I = static_cast<int>(instructions.size());
  if (instruction_of.empty() ? I != R : static_cast<int>(instruction_of.size()) != R)
    throw std::logic_error("GatedEncoder::forward: rows and instructions do not match");
  if (!shape_.gated && !instruction_of.empty())
    throw std::logic_error("GatedEncoder::forward: Concat takes one instruction per row");
  encode_instructions(instructions);  // first: an unknown word fails before the heavy work
  rows_ = R;
  frames_ = F;
  instructions_ = I;
  frame_of_ = frame_of;
  instruction_of_ = instruction_of;

  const size_t Fs = static_cast<size_t>(F), Rs = static_cast<size_t>(R);
  const int HW = shape_.height * shape_.width;
  if (layout == FrameLayout::chw) {
    frames_hwc_.resize(Fs * conv1_.shape().in_size());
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
  a1_.resize(Fs * conv1_.shape().out_size());
  a2_.resize(Fs * conv2_.shape().out_size());
  a3_.resize(Fs * conv3_.shape().out_size());
  conv1_.forward(input_, a1_.data(), F);
  conv2_.forward(a1_.data(), a2_.data(), F);
  conv3_.forward(a2_.data(), a3_.data(), F);
  const int P3 = conv3_.shape().positions(), C3 = conv3_.shape().out_channels, N = feature_size();
  features_.resize(Rs * N);
  if (frame_of_.empty()) {
    nn::Flatten::forward(a3_.data(), features_.data(), R, P3, C3);
  } else {  // each row gets a copy of its frame's features
    frame_features_.resize(Fs * N);
    nn::Flatten::forward(a3_.data(), frame_features_.data(), F, P3, C3);
    for (int r = 0; r < R; ++r)
      std::copy_n(frame_features_.data() + static_cast<size_t>(frame_of_[r]) * N, N,
                  features_.data() + static_cast<size_t>(r) * N);
  }

  output_.resize(Rs * output_size());
  if (shape_.gated) {
    attention_logits_.resize(static_cast<size_t>(I) * kGates);
    gates_.resize(static_cast<size_t>(I) * kGates);
    attention_.forward(instruction_.data(), attention_logits_.data(), I);
    nn::Sigmoid::forward(attention_logits_.data(), gates_.data(), gates_.size());
    const T* gates = gates_.data();
    if (!instruction_of_.empty()) {  // each row gets a copy of its instruction's gates
      row_gates_.resize(Rs * kGates);
      for (int r = 0; r < R; ++r)
        std::copy_n(gates_.data() + static_cast<size_t>(instruction_of_[r]) * kGates, kGates,
                    row_gates_.data() + static_cast<size_t>(r) * kGates);
      gates = row_gates_.data();
    }
    nn::GatedAttention::forward(features_.data(), gates, output_.data(), R, C3, P3);
  } else {
    nn::Concat::forward(features_.data(), N, instruction_.data(), shape_.hidden, output_.data(), R);
  }
}

template <class T>
void GatedEncoder<T>::backward(const T* d_output) {
  const int R = rows_, Fr = frames_, I = instructions_;
  const size_t Rs = static_cast<size_t>(R), Fs = static_cast<size_t>(Fr), Is = static_cast<size_t>(I);
  const int P3 = conv3_.shape().positions(), C3 = conv3_.shape().out_channels, F = feature_size();
  nn::zeroed(d_features_, Rs * F);
  nn::zeroed(d_instruction_, Is * shape_.hidden);
  nn::zeroed(d_a3_, Fs * conv3_.shape().out_size());
  nn::zeroed(d_a2_, Fs * conv2_.shape().out_size());
  nn::zeroed(d_a1_, Fs * conv1_.shape().out_size());

  if (shape_.gated) {
    nn::zeroed(d_gates_, Is * kGates);
    nn::zeroed(d_attention_logits_, Is * kGates);
    if (instruction_of_.empty()) {
      nn::GatedAttention::backward(features_.data(), gates_.data(), d_output, d_features_.data(), d_gates_.data(), R,
                                   C3, P3);
    } else {  // an instruction's gates: the sum over its rows
      nn::zeroed(d_row_gates_, Rs * kGates);
      nn::GatedAttention::backward(features_.data(), row_gates_.data(), d_output, d_features_.data(),
                                   d_row_gates_.data(), R, C3, P3);
      for (int r = 0; r < R; ++r)
        for (int j = 0; j < kGates; ++j)
          d_gates_[static_cast<size_t>(instruction_of_[r]) * kGates + j] += d_row_gates_[static_cast<size_t>(r) * kGates + j];
    }
    nn::Sigmoid::backward(gates_.data(), d_gates_.data(), d_attention_logits_.data(), Is * kGates);
    attention_.backward(instruction_.data(), attention_logits_.data(), d_attention_logits_.data(),
                        d_instruction_.data(), I);
  } else {
    nn::Concat::backward(d_output, d_features_.data(), F, d_instruction_.data(), shape_.hidden, R);
  }
  if (frame_of_.empty()) {
    nn::Flatten::backward(d_features_.data(), d_a3_.data(), R, P3, C3);
  } else {  // a frame's gradient is the sum over the rows that show it
    nn::zeroed(d_frame_features_, Fs * F);
    for (int r = 0; r < R; ++r) {
      const T* from = d_features_.data() + static_cast<size_t>(r) * F;
      T* to = d_frame_features_.data() + static_cast<size_t>(frame_of_[r]) * F;
      for (int j = 0; j < F; ++j) to[j] += from[j];
    }
    nn::Flatten::backward(d_frame_features_.data(), d_a3_.data(), Fr, P3, C3);
  }
  conv3_.backward(a2_.data(), a3_.data(), d_a3_.data(), d_a2_.data(), Fr);
  conv2_.backward(a1_.data(), a2_.data(), d_a2_.data(), d_a1_.data(), Fr);
  conv1_.backward(input_, a1_.data(), d_a1_.data(), nullptr, Fr);  // no gradient for the frames

  // The instruction gradients onto each sequence's last state (in instruction order), then
  // BPTT for all of them at once.
  const int N = static_cast<int>(tokens_.size()), E = shape_.embedding, H = shape_.hidden;
  nn::zeroed(d_states_, static_cast<size_t>(N) * H);
  for (int i = 0; i < I; ++i) {
    T* last = d_states_.data() + static_cast<size_t>(last_[sequence_of_[i]]) * H;
    for (int j = 0; j < H; ++j) last[j] += d_instruction_[static_cast<size_t>(i) * H + j];
  }
  nn::zeroed(d_words_, static_cast<size_t>(N) * E);
  gru_.backward(words_.data(), lengths_, states_.data(), caches_.data(), d_states_.data(), d_words_.data());
  embedding_.backward(tokens_.data(), N, d_words_.data());
}

template class GatedEncoder<float>;
template class GatedEncoder<double>;

}  // namespace raygate::train
