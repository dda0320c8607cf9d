// The recurrent Gated-Attention network (train/recurrent_model.hpp): the authors' state_dict
// names and shapes, the whole network's gradient through time against central finite
// differences (double, small image, episodes of different lengths), episodes independent
// of their batch, act() step by step equal to forward over whole episodes, and a memory
// task only a recurrent network can learn.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "generator/random.hpp"
#include "train/recurrent_model.hpp"
#include "train/rmsprop.hpp"
#include "train/nn/threads.hpp"

namespace raygate::train {
namespace {

RecurrentConfig small_config() {
  RecurrentConfig c;
  // Conv outputs 10x14 (a row and a column of the input left over), 4x6, 1x2: 128 features.
  // About the smallest image with a ragged convolution and two conv3 positions: the gradient
  // check's cost is its forwards' convolutions.
  c.height = 45, c.width = 61;
  c.embedding = 4, c.hidden = 6, c.linear = 7, c.lstm = 5, c.time_embedding = 3;
  return c;
}

template <class T>
std::vector<T> random_frames(const RecurrentConfig& c, int n, uint64_t seed) {
  Random rng(seed);
  std::vector<T> f(static_cast<size_t>(n) * 3 * c.height * c.width);
  for (T& v : f) v = static_cast<T>(rng.uniform());
  return f;
}

// Three episodes, unsorted lengths: the LSTM runs the longest first and drops each as it ends.
const std::vector<std::vector<int>> kInstructions{{0, 1, 2, 4, 10}, {0, 1, 2, 16}, {0, 1, 2, 4, 10}};
const std::vector<int> kLengths{3, 5, 1};
const std::vector<int> kActions{2, 0, 1, 0, 2, 2, 1, 0, 1};  // 9 steps, episode after episode

TEST(RecurrentModel, ParametersFollowTheAuthorsStateDict) {
  RecurrentModel net(RecurrentConfig{});
  std::vector<std::string> names;
  std::vector<std::vector<int>> shapes;
  for (auto* p : net.parameters()) names.push_back(p->name), shapes.push_back(p->shape);
  EXPECT_EQ(names, (std::vector<std::string>{
                       "conv1.weight", "conv1.bias", "conv2.weight", "conv2.bias", "conv3.weight", "conv3.bias",
                       "embedding.weight", "gru.weight_ih_l0", "gru.weight_hh_l0", "gru.bias_ih_l0", "gru.bias_hh_l0",
                       "attention.weight", "attention.bias", "time_emb_layer.weight", "linear.weight", "linear.bias",
                       "lstm.weight_ih", "lstm.weight_hh", "lstm.bias_ih", "lstm.bias_hh", "actor_linear.weight",
                       "actor_linear.bias"}));
  using Shape = std::vector<int>;
  EXPECT_EQ(shapes[0], (Shape{128, 3, 8, 8}));
  EXPECT_EQ(shapes[6], (Shape{17, 32}));
  EXPECT_EQ(shapes[7], (Shape{768, 32}));
  EXPECT_EQ(shapes[11], (Shape{64, 256}));
  EXPECT_EQ(shapes[13], (Shape{31, 32}));
  EXPECT_EQ(shapes[14], (Shape{256, 8704}));
  EXPECT_EQ(shapes[15], (Shape{256}));
  EXPECT_EQ(shapes[16], (Shape{1024, 256}));
  EXPECT_EQ(shapes[17], (Shape{1024, 256}));
  EXPECT_EQ(shapes[18], (Shape{1024}));
  EXPECT_EQ(shapes[19], (Shape{1024}));
  EXPECT_EQ(shapes[20], (Shape{3, 288}));
  EXPECT_EQ(shapes[21], (Shape{3}));
  // The count from the architecture: convs, embedding, GRU, attention, time embedding,
  // linear, LSTM, actor.
  const size_t convs = (128 * 3 * 64 + 128) + (64 * 128 * 16 + 64) + (64 * 64 * 16 + 64);
  const size_t instruction = 17 * 32 + 768 * 32 + 768 * 256 + 2 * 768 + 64 * 256 + 64;
  const size_t recurrent = 31 * 32 + (256 * 8704 + 256) + 2 * 1024 * 256 + 2 * 1024 + (3 * 288 + 3);
  EXPECT_EQ(net.parameter_count(), convs + instruction + recurrent);
  EXPECT_EQ(net.parameter_count(), 3217827u);
  EXPECT_EQ(net.feature_size(), 8704);
  EXPECT_THROW(net.parameter("fc.weight"), std::runtime_error);
}

TEST(RecurrentModel, InitialisationIsSeededAndPyTorchLike) {
  const RecurrentConfig c = small_config();
  RecurrentModel a(c, 5), b(c, 5), d(c, 6);
  for (const char* name : {"lstm.weight_hh", "time_emb_layer.weight", "actor_linear.weight"}) {
    EXPECT_EQ(a.parameter(name).value, b.parameter(name).value) << name;
    EXPECT_NE(a.parameter(name).value, d.parameter(name).value) << name;
  }
  const double bound = 1 / std::sqrt(double(c.lstm));  // U(-1/sqrt(H), 1/sqrt(H)), every LSTM tensor
  for (const char* name : {"lstm.weight_ih", "lstm.weight_hh", "lstm.bias_ih", "lstm.bias_hh"}) {
    const auto& w = a.parameter(name).value;
    const auto [lo, hi] = std::minmax_element(w.begin(), w.end());
    EXPECT_GE(*lo, -bound) << name;
    EXPECT_LE(*hi, bound) << name;
    EXPECT_LT(*lo, -0.5 * bound) << name;  // the whole range is used
    EXPECT_GT(*hi, 0.5 * bound) << name;
  }
  const RecurrentModel full(RecurrentConfig{}, 5);
  const auto& t = full.parameters()[13]->value;  // time_emb_layer.weight: N(0, 1)
  double mean = 0, sq = 0;
  for (float v : t) mean += v, sq += double(v) * v;
  mean /= t.size();
  EXPECT_NEAR(mean, 0, 0.15);
  EXPECT_NEAR(sq / t.size() - mean * mean, 1, 0.2);
}

// The whole network's backward against central differences of its loss, in double.
void check_gradient(LossKind loss) {
  SCOPED_TRACE(loss_kind_name(loss));
  nn::set_threads(1);
  const RecurrentConfig c = small_config();
  RecurrentNetwork<double> net(c, 9);
  const auto frames = random_frames<double>(c, 9, 4);
  auto objective = [&]() {
    std::vector<double> d(27);
    return loss == LossKind::huber ? huber_loss(net.probabilities(), kActions.data(), 9, 3, d.data())
                                   : cross_entropy_loss(net.logits(), kActions.data(), 9, 3, d.data());
  };
  net.zero_grad();
  net.forward(frames.data(), kInstructions, kLengths);
  EXPECT_NEAR(net.backward(kActions.data(), loss), objective(), 1e-12);
  Random pick(77);
  int checked = 0, kinks = 0;
  for (auto* p : net.parameters()) {
    // The time embedding's rows past the longest episode (5 steps) get no gradient.
    const size_t used = p->name == "time_emb_layer.weight" ? 5 * c.time_embedding : p->size();
    for (size_t i = used; i < p->size(); ++i) {
      ASSERT_EQ(p->grad[i], 0.0) << p->name << "[" << i << "]";
    }
    const int samples = static_cast<int>(std::min<size_t>(used, 8));
    for (int s = 0; s < samples; ++s) {
      const size_t i = used <= 8 ? s : pick.below(used);
      const double keep = p->value[i];
      auto central = [&](double h) {
        p->value[i] = keep + h;
        net.forward(frames.data(), kInstructions, kLengths);
        const double up = objective();
        p->value[i] = keep - h;
        net.forward(frames.data(), kInstructions, kLengths);
        const double down = objective();
        p->value[i] = keep;
        return (up - down) / (2 * h);
      };
      const double analytic = p->grad[i], tol = 1e-8;
      double fd = central(1e-6);
      if (std::fabs(analytic - fd) > tol + 1e-5 * std::fabs(fd)) {
        // A ReLU switching within the step makes the difference depend on the step: then
        // the element is counted, not compared. A smooth disagreement stays a failure.
        const double finer = central(1e-7);
        if (std::fabs(finer - fd) > tol + 1e-5 * std::fabs(fd)) {
          ++kinks;
          continue;
        }
        fd = finer;
      }
      EXPECT_NEAR(analytic, fd, tol + 1e-5 * std::fabs(fd)) << p->name << "[" << i << "]";
      ++checked;
    }
  }
  EXPECT_GT(checked, 150);
  EXPECT_LE(kinks, 3);
}

TEST(RecurrentModel, GradientThroughTimeMatchesFiniteDifferencesCrossEntropy) { check_gradient(LossKind::cross_entropy); }
TEST(RecurrentModel, GradientThroughTimeMatchesFiniteDifferencesHuber) { check_gradient(LossKind::huber); }

TEST(RecurrentModel, EpisodesDoNotDependOnTheirBatch) {
  nn::set_threads(2);
  const RecurrentConfig c = small_config();
  RecurrentNetwork<double> net(c, 4);
  const auto frames = random_frames<double>(c, 9, 6);
  net.forward(frames.data(), kInstructions, kLengths);
  ASSERT_EQ(net.steps(), 9);
  ASSERT_EQ(net.episodes(), 3);
  const std::vector<double> batched(net.logits(), net.logits() + 27);
  const size_t n = 3 * c.height * c.width;
  for (int e = 0, row = 0; e < 3; row += kLengths[e], ++e) {
    net.forward(frames.data() + row * n, {kInstructions[e]}, {kLengths[e]});
    for (int i = 0; i < 3 * kLengths[e]; ++i) EXPECT_NEAR(net.logits()[i], batched[3 * row + i], 1e-12) << e;
  }
  // HWC frames give the same numbers.
  std::vector<double> hwc(frames.size());
  const int HW = c.height * c.width;
  for (int b = 0; b < 9; ++b)
    for (int p = 0; p < HW; ++p)
      for (int ch = 0; ch < 3; ++ch) hwc[(b * HW + p) * 3 + ch] = frames[(b * 3 + ch) * HW + p];
  net.forward(hwc.data(), kInstructions, kLengths, FrameLayout::hwc);
  for (int i = 0; i < 27; ++i) EXPECT_EQ(net.logits()[i], batched[i]);
}

// Rollouts: act() one step at a time, episodes joining and leaving the batch, gives what
// forward over the whole episodes gives.
TEST(RecurrentModel, ActStepByStepEqualsForwardOverEpisodes) {
  nn::set_threads(2);
  const RecurrentConfig c = small_config();
  RecurrentNetwork<double> net(c, 5);
  const auto frames = random_frames<double>(c, 9, 7);
  net.forward(frames.data(), kInstructions, kLengths);
  const std::vector<double> whole(net.logits(), net.logits() + 27);
  const std::vector<double> h_whole(net.hidden_states(), net.hidden_states() + 9 * c.lstm);
  const size_t n = 3 * c.height * c.width;
  const int offset[] = {0, 3, 8};
  // Episode 1 starts first, episode 0 joins at its second step, episode 2 at its fourth.
  std::vector<RecurrentState<double>> states(3);
  const int start[] = {1, 0, 3};
  for (int tick = 0; tick < 5; ++tick) {
    std::vector<int> running;
    for (int e = 0; e < 3; ++e)
      if (tick >= start[e] && tick - start[e] < kLengths[e]) running.push_back(e);
    std::vector<double> batch;
    std::vector<std::vector<int>> instructions;
    std::vector<RecurrentState<double>> mine;
    for (int e : running) {
      const int row = offset[e] + tick - start[e];
      batch.insert(batch.end(), frames.begin() + row * n, frames.begin() + (row + 1) * n);
      instructions.push_back(kInstructions[e]);
      mine.push_back(states[e]);
    }
    net.act(batch.data(), instructions, mine);
    for (size_t k = 0; k < running.size(); ++k) {
      const int e = running[k], row = offset[e] + tick - start[e];
      states[e] = mine[k];
      EXPECT_EQ(states[e].step, tick - start[e] + 1);
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(net.logits()[3 * k + a], whole[3 * row + a], 1e-12) << "episode " << e << " tick " << tick;
      for (int j = 0; j < c.lstm; ++j) EXPECT_NEAR(states[e].h[j], h_whole[row * c.lstm + j], 1e-12);
    }
  }
  EXPECT_THROW(net.backward(kActions.data(), LossKind::cross_entropy), std::runtime_error);  // no backward after act
}

TEST(RecurrentModel, BackwardAccumulates) {
  nn::set_threads(1);
  RecurrentNetwork<double> net(small_config(), 2);
  const auto frames = random_frames<double>(net.config(), 9, 5);
  net.forward(frames.data(), kInstructions, kLengths);
  net.zero_grad();
  net.backward(kActions.data(), LossKind::huber);
  std::vector<std::vector<double>> once;
  for (auto* p : net.parameters()) once.push_back(p->grad);
  net.backward(kActions.data(), LossKind::huber);
  auto params = net.parameters();
  for (size_t k = 0; k < params.size(); ++k)
    for (size_t i = 0; i < once[k].size(); i += 7)
      ASSERT_NEAR(params[k]->grad[i], 2 * once[k][i], 1e-12 + 1e-9 * std::fabs(once[k][i])) << params[k]->name;
}

// As the feed-forward networks: training is bitwise reproducible for a thread count, however
// the buffers happen to be aligned.
TEST(RecurrentModel, TrainingIsBitwiseDeterministicForAThreadCount) {
  nn::set_threads(2);
  const RecurrentConfig c = small_config();
  const auto frames = random_frames<float>(c, 9, 8);
  std::vector<std::vector<float>> finals;
  for (int run = 0; run < 2; ++run) {
    std::vector<char> shift(run * 40 + 8);  // moves later allocations
    RecurrentModel m(c, 10);
    RMSProp<float> opt(m.parameters(), RMSPropOptions{});
    for (int step = 0; step < 4; ++step) {
      m.zero_grad();
      m.forward(frames.data(), kInstructions, kLengths);
      m.backward(kActions.data(), LossKind::huber);
      opt.step();
    }
    for (auto* p : m.parameters()) finals.push_back(p->value);
  }
  const size_t n = finals.size() / 2;
  for (size_t k = 0; k < n; ++k) EXPECT_EQ(finals[k], finals[n + k]) << "parameter " << k;
}

TEST(RecurrentModel, RejectsBadInput) {
  RecurrentModel net(small_config(), 1);
  const auto frames = random_frames<float>(net.config(), 32, 1);
  auto message = [&](auto call) {
    try {
      call();
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message([&] { net.forward(frames.data(), {{0, 1}}, {0}); }), "episode 0 has no steps");
  EXPECT_EQ(message([&] { net.forward(frames.data(), {{0, 1}, {2}}, {2}); }), "1 episode lengths for 2 episodes");
  EXPECT_EQ(message([&] { net.forward(frames.data(), {{0, 1}}, {32}); }),
            "episode 0 reaches step 31, past the time embedding's last index 30");
  EXPECT_NO_THROW(net.forward(frames.data(), {{0, 1}}, {31}));  // steps 0..30
  EXPECT_EQ(message([&] { net.forward(frames.data(), {{}}, {2}); }), "episode 0 has an empty instruction");
  EXPECT_NE(message([&] { net.forward(frames.data(), {{17}}, {2}); }).find("token id 17"), std::string::npos);
  std::vector<RecurrentState<float>> states(1);
  states[0].step = 31;
  EXPECT_EQ(message([&] { net.act(frames.data(), {{0, 1}}, states); }),
            "episode 0 reaches step 31, past the time embedding's last index 30");
  states[0] = RecurrentState<float>{};
  states[0].h.assign(4, 0.f);
  states[0].c.assign(4, 0.f);
  EXPECT_EQ(message([&] { net.act(frames.data(), {{0, 1}}, states); }), "episode 0's state is not two vectors of 5");
  EXPECT_EQ(message([&] { net.backward(kActions.data(), LossKind::huber); }),
            "backward needs a forward over whole episodes first");
  RecurrentConfig tiny = small_config();
  tiny.width = 40;
  EXPECT_THROW(RecurrentModel{tiny}, std::runtime_error);
}

// Two episodes with the same instruction whose frames differ only at step 0: from step 1 on
// their inputs (frame, instruction, step index) are identical, so only a memory of the first
// frame can give them different actions.
TEST(RecurrentModel, LearnsWhatOnlyAMemoryCanTell) {
  nn::set_threads(1);
  RecurrentConfig c = small_config();
  c.height = 44, c.width = 44;  // 1x1 after conv3: 64 features
  c.linear = 16, c.lstm = 16;
  RecurrentModel net(c, 3);
  const int T = 4;
  const size_t n = 3 * c.height * c.width;
  std::vector<float> frames(2 * T * n, 0.5f);
  std::fill_n(frames.begin(), n, 1.0f);              // episode 0, step 0: bright
  std::fill_n(frames.begin() + T * n, n, 0.0f);      // episode 1, step 0: dark
  const std::vector<int> actions{2, 0, 0, 0, 2, 1, 1, 1};
  const std::vector<std::vector<int>> instructions{{0, 1, 2, 16}, {0, 1, 2, 16}};
  RMSPropOptions o;
  o.lr = 5e-3;
  RMSProp<float> optimiser(net.parameters(), o);
  double first = 0, loss = 0;
  for (int step = 0; step < 200; ++step) {
    net.zero_grad();
    net.forward(frames.data(), instructions, {T, T});
    loss = net.backward(actions.data(), LossKind::cross_entropy);
    optimiser.step();
    if (step == 0) first = loss;
  }
  net.forward(frames.data(), instructions, {T, T});
  for (int r = 0; r < 2 * T; ++r) {
    const float* p = net.probabilities() + 3 * r;
    EXPECT_EQ(std::max_element(p, p + 3) - p, actions[r]) << "step " << r % T << " of episode " << r / T;
  }
  EXPECT_LT(loss, 0.3 * first);
}

}  // namespace
}  // namespace raygate::train
