#pragma once
// The second half of a comparison with a PyTorch reference run: after our backward, every
// gradient against PyTorch's "grad.NAME" tensors, then one RMSProp step against its
// "step.NAME" weights. Shared by nn_torch_test and recurrent_torch_test.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "tests/tensor_file.hpp"
#include "train/rmsprop.hpp"

namespace raygate::train {

template <class Net>
void expect_torch_gradients_and_step(Net& model, RMSProp<float>& optimiser, const Tensors& torch, float lr) {
  for (auto* p : model.parameters()) {
    SCOPED_TRACE(p->name);
    const auto& g = torch.at("grad." + p->name).data;
    ASSERT_EQ(g.size(), p->size());
    float scale = 0;
    for (float v : g) scale = std::max(scale, std::fabs(v));
    ASSERT_GT(scale, 0);  // every tensor is reached by the reference's inputs
    for (size_t i = 0; i < g.size(); ++i) ASSERT_NEAR(p->grad[i], g[i], 1e-6f + 2e-4f * scale) << i;
  }
  std::map<std::string, std::vector<float>> grads;
  for (auto* p : model.parameters()) grads[p->name] = p->grad;
  optimiser.step();
  // RMSprop's first step is about lr / sqrt(1 - alpha) * sign(g): exact wherever the gradient's
  // sign is certain; where it is rounding noise only the step's size is bounded.
  for (auto* p : model.parameters()) {
    SCOPED_TRACE(p->name);
    const auto& w = torch.at("step." + p->name).data;
    const auto& g = torch.at("grad." + p->name).data;
    float scale = 0;
    for (float v : g) scale = std::max(scale, std::fabs(v));
    for (size_t i = 0; i < w.size(); ++i) {
      if (std::fabs(g[i]) > 1e-2f * scale && std::fabs(grads[p->name][i] - g[i]) < 1e-3f * std::fabs(g[i]))
        ASSERT_NEAR(p->value[i], w[i], 1e-6f) << i;
      else
        ASSERT_NEAR(p->value[i], w[i], 2.1f * lr * 10) << i;
    }
  }
}

}  // namespace raygate::train
