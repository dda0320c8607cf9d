#include "train/learned_policy.hpp"

#include <algorithm>
#include <stdexcept>

#include "generator/catalog.hpp"
#include "generator/random.hpp"
#include "train/checkpoint.hpp"
#include "train/model_state.hpp"
#include "train/nn/threads.hpp"

namespace raygate::train {

int argmax(const float* values, int n) {
  int best = 0;
  for (int i = 1; i < n; ++i)
    if (values[i] > values[best]) best = i;
  return best;
}

int draw(const float* probabilities, int n, double coin) {
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    sum += probabilities[i];
    if (coin < sum) return i;
  }
  return n - 1;
}

int choose_action(const float* probabilities, int n, ActionChoice choice, uint64_t episode_seed, int step) {
  // The salt keeps these coins apart from the DAgger mixture's (generator/mixture_policy).
  constexpr uint64_t kActionCoinSalt = 0xBB67AE8584CAA73Bull;
  return choice == ActionChoice::greedy ? argmax(probabilities, n)
                                        : draw(probabilities, n, step_coin(episode_seed, step, kActionCoinSalt));
}

ActionChoice parse_action_choice(const std::string& name) {
  if (name == "greedy") return ActionChoice::greedy;
  if (name == "sample") return ActionChoice::sample;
  throw std::invalid_argument("action choice must be greedy or sample, not '" + name + "'");
}

std::string action_choice_name(ActionChoice c) { return c == ActionChoice::sample ? "sample" : "greedy"; }

LearnedPolicy::LearnedPolicy(std::unique_ptr<Model> model, int threads, int max_batch, ActionChoice choice)
    : model_(std::move(model)), threads_(nn::threads_for(threads)), max_batch_(max_batch), choice_(choice) {
  if (!model_) throw std::invalid_argument("learned policy without a model");
  if (max_batch_ < 1) throw std::invalid_argument("learned policy batch must be at least 1");
}

LearnedPolicy::LearnedPolicy(std::unique_ptr<RecurrentModel> model, int threads, int max_batch, ActionChoice choice)
    : recurrent_(std::move(model)), threads_(nn::threads_for(threads)), max_batch_(max_batch), choice_(choice) {
  if (!recurrent_) throw std::invalid_argument("learned policy without a model");
  if (max_batch_ < 1) throw std::invalid_argument("learned policy batch must be at least 1");
}

int LearnedPolicy::height() const { return model_ ? model_->config().height : recurrent_->config().height; }
int LearnedPolicy::width() const { return model_ ? model_->config().width : recurrent_->config().width; }

std::string LearnedPolicy::name() const {
  const ModelKind kind = model_ ? model_->kind() : ModelKind::ga_lstm;
  return "learned-" + model_kind_name(kind) + (choice_ == ActionChoice::sample ? "-sampled" : "");
}

void LearnedPolicy::prepare(const std::vector<Observation>& batch, size_t begin, size_t n) {
  const Catalog& catalog = Catalog::standard();
  const size_t frame = static_cast<size_t>(height()) * width() * 3;
  frames_.resize(n * frame);
  tokens_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Observation& o = batch[begin + i];
    if (!o.frame || !o.episode) throw std::invalid_argument("the learned policy needs each observation's frame and episode");
    constexpr float scale = 1.0f / 255.0f;
    float* dst = frames_.data() + i * frame;
    for (size_t k = 0; k < frame; ++k) dst[k] = o.frame[k] * scale;
    const auto& t = catalog.instruction(o.episode->instruction_id).tokens;
    tokens_[i].assign(t.begin(), t.end());
  }
}

void LearnedPolicy::act(const std::vector<Observation>& batch, std::vector<Action>& actions) {
  actions.resize(batch.size());
  if (batch.empty()) return;
  nn::set_threads(threads_);
  if (recurrent_) return act_recurrent(batch, actions);
  const int classes = model_->config().actions;
  for (size_t begin = 0; begin < batch.size(); begin += max_batch_) {
    const size_t n = std::min(batch.size() - begin, static_cast<size_t>(max_batch_));
    prepare(batch, begin, n);
    model_->forward(frames_.data(), tokens_, FrameLayout::hwc);
    const float* p = model_->probabilities();
    for (size_t i = 0; i < n; ++i) {
      const Observation& o = batch[begin + i];
      const float* pi = p + i * classes;
      const int step = o.state ? o.state->steps : 0;
      actions[begin + i] = static_cast<Action>(choose_action(pi, classes, choice_, o.episode->seed, step));
    }
  }
}

void LearnedPolicy::act_recurrent(const std::vector<Observation>& batch, std::vector<Action>& actions) {
  const int classes = recurrent_->config().actions;
  std::map<const Episode*, RecurrentState<float>> kept;
  std::vector<RecurrentState<float>> states;
  for (size_t begin = 0; begin < batch.size(); begin += max_batch_) {
    const size_t n = std::min(batch.size() - begin, static_cast<size_t>(max_batch_));
    prepare(batch, begin, n);
    states.assign(n, {});
    for (size_t i = 0; i < n; ++i) {
      const Observation& o = batch[begin + i];
      const int step = o.state ? o.state->steps : 0;
      if (step == 0) continue;  // an episode's start: zero memory
      auto it = memory_.find(o.episode);
      if (it == memory_.end() || it->second.step != step)
        throw std::invalid_argument("the recurrent policy did not see the steps before step " + std::to_string(step) +
                                    " of episode " + std::to_string(o.episode->seed) +
                                    ": it must act on every step of an episode, in order");
      states[i] = std::move(it->second);
    }
    recurrent_->act(frames_.data(), tokens_, states, FrameLayout::hwc);
    const float* p = recurrent_->probabilities();
    for (size_t i = 0; i < n; ++i) {
      const Observation& o = batch[begin + i];
      const int step = o.state ? o.state->steps : 0;
      actions[begin + i] = static_cast<Action>(choose_action(p + i * classes, classes, choice_, o.episode->seed, step));
      kept[o.episode] = std::move(states[i]);
    }
  }
  memory_ = std::move(kept);
}

std::unique_ptr<LearnedPolicy> load_learned_policy(const std::string& checkpoint, int threads, ActionChoice choice) {
  if (load_checkpoint_header(checkpoint).model_kind == model_kind_name(ModelKind::ga_lstm))
    return std::make_unique<LearnedPolicy>(load_recurrent_model(checkpoint), threads, 64, choice);
  return std::make_unique<LearnedPolicy>(load_model(checkpoint), threads, 64, choice);
}

}  // namespace raygate::train
