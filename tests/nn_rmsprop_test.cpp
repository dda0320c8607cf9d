// RMSProp against torch.optim.RMSprop (PyTorch 1.13, float64): three steps from the same
// start and gradients, for each option (plain, momentum, centred, weight decay, all).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "train/rmsprop.hpp"

namespace raygate::train {
namespace {

std::vector<double> run(const RMSPropOptions& o) {
  nn::Parameter<double> w("w", {3});
  w.value = {0.5, -1.2, 3.0};
  RMSProp<double> opt({&w}, o);
  for (const std::vector<double>& g : {std::vector<double>{0.1, -0.2, 0.3}, {-0.05, 0.4, 0.0}, {0.2, 0.2, -0.1}}) {
    w.grad = g;
    opt.step();
  }
  EXPECT_EQ(opt.steps(), 3);
  return w.value;
}

void expect_values(const RMSPropOptions& o, std::vector<double> expected) {
  const auto got = run(o);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(got[i], expected[i], 1e-12) << i;
}

RMSPropOptions with_lr() {
  RMSPropOptions o;
  o.lr = 0.01;
  return o;
}

TEST(NnRMSProp, PlainMatchesPyTorch) { expect_values(with_lr(), {0.357427456741497, -1.23056246937262, 2.93190984323546}); }

TEST(NnRMSProp, MomentumMatchesPyTorch) {
  auto o = with_lr();
  o.momentum = 0.9;
  expect_values(o, {0.226838784407061, -1.14014160342296, 2.76090990023544});
}

TEST(NnRMSProp, CenteredMatchesPyTorch) {
  auto o = with_lr();
  o.centered = true;
  expect_values(o, {0.356445892295626, -1.23028917774386, 2.93146740029679});
}

TEST(NnRMSProp, WeightDecayMatchesPyTorch) {
  auto o = with_lr();
  o.weight_decay = 0.1;
  expect_values(o, {0.321634753811868, -1.18641185186682, 2.82924463552148});
}

TEST(NnRMSProp, AllOptionsMatchPyTorch) {
  auto o = with_lr();
  o.momentum = 0.5, o.centered = true, o.weight_decay = 0.05;
  expect_values(o, {0.272333482652022, -1.17592082734216, 2.76876251875612});
}

TEST(NnRMSProp, StateKindsAndBadOptions) {
  nn::Parameter<float> w("w", {2});
  auto o = with_lr();
  o.momentum = 0.9;
  RMSProp<float> opt({&w}, o);
  EXPECT_EQ(opt.state_kinds(), (std::vector<std::string>{"square_avg", "momentum_buffer"}));
  EXPECT_EQ(opt.state("square_avg", 0).size(), 2u);
  EXPECT_THROW(opt.state("grad_avg", 0), std::runtime_error);
  RMSPropOptions bad;
  bad.lr = std::nan("");
  EXPECT_THROW(RMSProp<float>({&w}, bad), std::runtime_error);
  bad = RMSPropOptions{};
  bad.alpha = 1.5;
  EXPECT_THROW(bad.validate(), std::runtime_error);
}

TEST(NnRMSProp, LargeParameterUsesEveryChunk) {
  // More elements than one parallel chunk: every element gets the same update rule.
  nn::Parameter<float> w("w", {100000});
  for (size_t i = 0; i < w.size(); ++i) w.value[i] = 1.f, w.grad[i] = (i % 2 ? 0.5f : -0.5f);
  RMSProp<float> opt({&w}, with_lr());
  opt.step();
  // First step: square_avg = 0.01 g^2, so the step is lr * g / (0.1 |g| + eps) = 0.1 sign(g).
  for (size_t i = 0; i < w.size(); ++i) ASSERT_NEAR(w.value[i], i % 2 ? 0.9f : 1.1f, 1e-6) << i;
}

}  // namespace
}  // namespace raygate::train
