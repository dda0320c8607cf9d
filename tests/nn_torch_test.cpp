// Our networks against PyTorch's on the same weights and inputs: the test writes the weights
// (as a state_dict), frames, tokens and actions to a tensor file, bench/torch_reference.py
// runs one forward, Huber loss, backward and RMSprop step, and the results must agree.
// Needs torch for /usr/bin/python3 (Debian's python3-torch): skipped without it, failed under CI=true.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>


#include "generator/random.hpp"
#include "train/model.hpp"
#include "train/nn/threads.hpp"
#include "tests/requirement.hpp"
#include "tests/scratch_test.hpp"
#include "tests/tensor_file.hpp"
#include "tests/torch_step_check.hpp"

namespace raygate::train {
namespace {

void compare_with_torch(ModelKind kind) {
  RAYGATE_REQUIRE(python_can_import("torch"), "no PyTorch for /usr/bin/python3 (Debian's python3-torch)");
  nn::set_threads(2);
  ModelConfig c;  // the real architecture, on a small image
  c.kind = kind;
  c.height = 60, c.width = 76;
  Model model(c, 21);
  const int B = 4;
  const std::vector<std::vector<int>> instructions{{0, 1, 2, 4, 10}, {0, 1, 2, 9, 12, 5}, {0, 1, 2, 4, 10}, {0, 1, 2, 16}};
  const std::vector<int> actions{2, 0, 1, 2};
  Random rng(5);
  std::vector<float> frames(static_cast<size_t>(B) * 3 * c.height * c.width);
  for (float& v : frames) v = static_cast<float>(rng.below(256)) / 255.f;

  const ScratchDir dir(std::string("nn-torch-") + model_kind_name(kind));
  const std::string in = dir / "in.bin", out = dir / "out.bin";
  {
    std::ofstream f(in, std::ios::binary);
    write_parameters(f, model);
    write_tensor(f, "frames", {B, 3, uint32_t(c.height), uint32_t(c.width)}, frames.data());
    for (int b = 0; b < B; ++b) {
      std::vector<float> t(instructions[b].begin(), instructions[b].end());
      write_tensor(f, "tokens." + std::to_string(b), {uint32_t(t.size())}, t.data());
    }
    std::vector<float> a(actions.begin(), actions.end());
    write_tensor(f, "actions", {B}, a.data());
  }
  const double lr = 1e-3;
  const std::string cmd = std::string("/usr/bin/python3 ") + RAYGATE_SOURCE_DIR + "/bench/torch_reference.py compare " + in +
                          " " + out + " --model " + model_kind_name(kind) + " --height " + std::to_string(c.height) +
                          " --width " + std::to_string(c.width) + " --lr 0.001";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const Tensors torch = read_tensors(out);

  RMSPropOptions o;
  o.lr = lr;
  RMSProp<float> optimiser(model.parameters(), o);
  model.zero_grad();
  model.forward(frames.data(), instructions);
  for (int i = 0; i < B * 3; ++i) EXPECT_NEAR(model.probabilities()[i], torch.at("probabilities").data[i], 2e-6) << i;
  for (int i = 0; i < B * 3; ++i) EXPECT_NEAR(model.logits()[i], torch.at("logits").data[i], 2e-5) << i;
  if (kind == ModelKind::gated_attention) {
    for (int i = 0; i < B * 64; ++i) EXPECT_NEAR(model.attention()[i], torch.at("attention").data[i], 1e-6) << i;
  }
  const double loss = model.backward(actions.data(), LossKind::huber);
  EXPECT_NEAR(loss, torch.at("loss").data[0], 1e-7);

  expect_torch_gradients_and_step(model, optimiser, torch, lr);
}

TEST(NnTorch, GatedAttentionMatchesPyTorch) { compare_with_torch(ModelKind::gated_attention); }
TEST(NnTorch, ConcatMatchesPyTorch) { compare_with_torch(ModelKind::concat); }

}  // namespace
}  // namespace raygate::train
