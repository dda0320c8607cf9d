// Losses against values computed with PyTorch 1.13 (HuberLoss(delta=1) / SmoothL1Loss on the
// softmax probabilities vs one-hot, CrossEntropyLoss on the logits), in double.
#include <gtest/gtest.h>

#include <vector>

#include "train/loss.hpp"
#include "train/nn/softmax.hpp"

namespace raygate::train {
namespace {

const std::vector<double> kLogits{0.5, -1.0, 2.0, 1.5, 0.2, -0.3};
const std::vector<int> kActions{2, 0};

TEST(NnLoss, HuberOnSoftmaxMatchesPyTorch) {
  std::vector<double> p(6), dp(6), dlogits(6, 0.0);
  nn::Softmax::forward(kLogits.data(), p.data(), 2, 3);
  const double loss = huber_loss(p.data(), kActions.data(), 2, 3, dp.data());
  nn::Softmax::backward(p.data(), dp.data(), dlogits.data(), 2, 3);
  EXPECT_NEAR(loss, 0.018341143657792918, 1e-15);
  const double expected[] = {0.009099564141165159, 0.0011426763843707867, -0.010242240525535944,
                             -0.016444747771952775, 0.011125679099297334, 0.005319068672655444};
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(dlogits[i], expected[i], 1e-15) << i;
}

TEST(NnLoss, HuberLinearBeyondDeltaMatchesPyTorch) {
  const std::vector<double> x{2.5, -0.3, 0.1};  // differences 2.5, -1.3, 0.1 from one-hot(1)
  const int action = 1;
  std::vector<double> dx(3);
  EXPECT_NEAR(huber_loss(x.data(), &action, 1, 3, dx.data()), 0.935, 1e-15);
  EXPECT_NEAR(dx[0], 1.0 / 3, 1e-15);
  EXPECT_NEAR(dx[1], -1.0 / 3, 1e-15);
  EXPECT_NEAR(dx[2], 0.1 / 3, 1e-15);
}

TEST(NnLoss, CrossEntropyMatchesPyTorch) {
  std::vector<double> d(6);
  EXPECT_NEAR(cross_entropy_loss(kLogits.data(), kActions.data(), 2, 3, d.data()), 0.3022234015129553, 1e-15);
  const double expected[] = {0.08764519607001835, 0.019556286635343725, -0.10720148270536206,
                             -0.1522539082533902, 0.09477186590427382, 0.05748204234911643};
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(d[i], expected[i], 1e-15) << i;
}

TEST(NnLoss, FloatAgreesAndLargeLogitsStayFinite) {
  const std::vector<float> logits{1000.f, -1000.f, 0.f};
  const int action = 1;
  std::vector<float> d(3);
  const double loss = cross_entropy_loss(logits.data(), &action, 1, 3, d.data());
  EXPECT_NEAR(loss, 2000.0, 1e-9);
  EXPECT_NEAR(d[0], 1.f, 1e-6);
  EXPECT_NEAR(d[1], -1.f, 1e-6);
}

TEST(NnLoss, RejectsActionsOutsideTheRange) {
  std::vector<double> p{0.2, 0.3, 0.5}, d(3);
  const int bad = 3;
  EXPECT_THROW(huber_loss(p.data(), &bad, 1, 3, d.data()), std::runtime_error);
  EXPECT_THROW(cross_entropy_loss(p.data(), &bad, 1, 3, d.data()), std::runtime_error);
  EXPECT_EQ(parse_loss_kind("cross-entropy"), LossKind::cross_entropy);
  EXPECT_THROW(parse_loss_kind("l2"), std::runtime_error);
}

}  // namespace
}  // namespace raygate::train
