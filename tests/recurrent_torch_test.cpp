// The recurrent network against PyTorch's on the same weights and episodes: the test writes
// the weights (as a state_dict, in our order), frames, tokens, lengths and actions to a tensor
// file; bench/torch_lstm_reference.py loads them with strict=True into an nn.LSTMCell-based
// module, runs the episodes, the cross-entropy loss, backward and one RMSprop step, and the
// results must agree. Needs torch for /usr/bin/python3 (Debian's python3-torch): skipped
// without it, failed under CI=true.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>

#include "generator/random.hpp"
#include "train/recurrent_model.hpp"
#include "train/rmsprop.hpp"
#include "train/nn/threads.hpp"
#include "tests/requirement.hpp"
#include "tests/scratch_test.hpp"
#include "tests/tensor_file.hpp"
#include "tests/torch_step_check.hpp"

namespace raygate::train {
namespace {

TEST(RecurrentTorch, EpisodesAndOneRMSPropStepMatchPyTorch) {
  RAYGATE_REQUIRE(python_can_import("torch"), "no PyTorch for /usr/bin/python3 (Debian's python3-torch)");
  nn::set_threads(2);
  RecurrentConfig c;  // the real architecture, on a small image (conv3 2x3: linear 384 -> 256)
  c.height = 60, c.width = 76;
  RecurrentModel model(c, 21);
  // Two episodes of different lengths, the shorter first.
  const std::vector<std::vector<int>> instructions{{0, 1, 2, 4, 10}, {0, 1, 2, 9, 12, 5}};
  const std::vector<int> lengths{3, 6};
  const int N = 9;
  const std::vector<int> actions{2, 0, 1, 2, 2, 1, 0, 2, 0};
  Random rng(5);
  std::vector<float> frames(static_cast<size_t>(N) * 3 * c.height * c.width);
  for (float& v : frames) v = static_cast<float>(rng.below(256)) / 255.f;

  const ScratchDir dir("recurrent-torch");
  const std::string in = dir / "in.bin", out = dir / "out.bin";
  {
    std::ofstream f(in, std::ios::binary);
    write_parameters(f, model);
    write_tensor(f, "frames", {N, 3, uint32_t(c.height), uint32_t(c.width)}, frames.data());
    for (size_t e = 0; e < instructions.size(); ++e) {
      std::vector<float> t(instructions[e].begin(), instructions[e].end());
      write_tensor(f, "tokens." + std::to_string(e), {uint32_t(t.size())}, t.data());
    }
    const std::vector<float> l(lengths.begin(), lengths.end()), a(actions.begin(), actions.end());
    write_tensor(f, "lengths", {uint32_t(l.size())}, l.data());
    write_tensor(f, "actions", {N}, a.data());
  }
  const double lr = 1e-3;
  const std::string cmd = std::string("/usr/bin/python3 ") + RAYGATE_SOURCE_DIR + "/bench/torch_lstm_reference.py compare " +
                          in + " " + out + " --height " + std::to_string(c.height) + " --width " +
                          std::to_string(c.width) + " --lr 0.001";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const Tensors torch = read_tensors(out);

  RMSPropOptions o;
  o.lr = lr;
  RMSProp<float> optimiser(model.parameters(), o);
  model.zero_grad();
  model.forward(frames.data(), instructions, lengths);
  ASSERT_EQ(torch.at("logits").data.size(), size_t(N * 3));
  for (int i = 0; i < N * 3; ++i) EXPECT_NEAR(model.logits()[i], torch.at("logits").data[i], 2e-5) << i;
  for (int i = 0; i < N * 3; ++i) EXPECT_NEAR(model.probabilities()[i], torch.at("probabilities").data[i], 2e-6) << i;
  for (int i = 0; i < 2 * 64; ++i) EXPECT_NEAR(model.attention()[i], torch.at("attention").data[i], 1e-6) << i;
  const double loss = model.backward(actions.data(), LossKind::cross_entropy);
  EXPECT_NEAR(loss, torch.at("loss").data[0], 1e-6);

  expect_torch_gradients_and_step(model, optimiser, torch, lr);
}

}  // namespace
}  // namespace raygate::train
