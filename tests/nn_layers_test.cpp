// Every layer's backward against an independent derivative: Ceres' Jet forward-mode autodiff
// of a plain templated reference forward (written here from the layer's definition, in
// double), contracted with a random upstream gradient. Gradients are pre-filled with random
// values first, so a backward that overwrote instead of accumulating fails.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

#include <ceres/jet.h>

#include "generator/random.hpp"
#include "train/nn/concat.hpp"
#include "train/nn/conv2d.hpp"
#include "train/nn/embedding.hpp"
#include "train/nn/flatten.hpp"
#include "train/nn/gated_attention.hpp"
#include "train/nn/gru.hpp"
#include "train/nn/linear.hpp"
#include "train/nn/lstm.hpp"
#include "train/nn/relu.hpp"
#include "train/nn/sigmoid.hpp"
#include "train/nn/softmax.hpp"
#include "train/nn/threads.hpp"

namespace raygate::train::nn {
namespace {

constexpr int kChunk = 8;
using Jet = ceres::Jet<double, kChunk>;
using Arrays = std::vector<std::vector<double>>;
// Runs the layer under test (double instantiation): forward on `in`, then backward with
// upstream `dout`, adding into `grads` (one array per entry of `in`). Returns the output.
using LayerRun = std::function<std::vector<double>(const Arrays& in, const std::vector<double>& dout, Arrays& grads)>;

std::vector<double> random_vector(size_t n, Random& rng, double lo = -1, double hi = 1) {
  std::vector<double> v(n);
  for (double& x : v) x = rng.uniform(lo, hi);
  return v;
}

// The generic check (after dlib's test_layer). `reference` is a generic callable
// (const std::vector<std::vector<S>>&) -> std::vector<S> for S = double and S = Jet.
template <class Reference>
void check_layer(const char* what, const Arrays& inputs, Reference reference, const LayerRun& run, double tol = 1e-9) {
  SCOPED_TRACE(what);
  Random rng(1234);
  const std::vector<double> expected_out = reference(inputs);
  const std::vector<double> dout = random_vector(expected_out.size(), rng);
  Arrays before(inputs.size()), grads(inputs.size());
  for (size_t i = 0; i < inputs.size(); ++i) before[i] = grads[i] = random_vector(inputs[i].size(), rng);
  const std::vector<double> out = run(inputs, dout, grads);

  ASSERT_EQ(out.size(), expected_out.size());
  for (size_t j = 0; j < out.size(); ++j) ASSERT_NEAR(out[j], expected_out[j], tol * (1 + std::fabs(expected_out[j]))) << "output " << j;

  // d(dout . f(inputs)) / d(input element), kChunk elements per Jet pass.
  std::vector<std::pair<size_t, size_t>> elements;
  for (size_t i = 0; i < inputs.size(); ++i)
    for (size_t e = 0; e < inputs[i].size(); ++e) elements.emplace_back(i, e);
  size_t checked = 0;
  for (size_t start = 0; start < elements.size(); start += kChunk) {
    std::vector<std::vector<Jet>> jets(inputs.size());
    for (size_t i = 0; i < inputs.size(); ++i)
      for (double v : inputs[i]) jets[i].emplace_back(v);
    const size_t n = std::min<size_t>(kChunk, elements.size() - start);
    for (size_t k = 0; k < n; ++k) jets[elements[start + k].first][elements[start + k].second].v[k] = 1.0;
    const std::vector<Jet> f = reference(jets);
    for (size_t k = 0; k < n; ++k) {
      double expected = 0;
      for (size_t j = 0; j < f.size(); ++j) expected += dout[j] * f[j].v[k];
      const auto [i, e] = elements[start + k];
      const double got = grads[i][e] - before[i][e];
      ASSERT_NEAR(got, expected, tol * (1 + std::fabs(expected))) << "gradient of input " << i << " element " << e;
      ++checked;
    }
  }
  EXPECT_EQ(checked, elements.size());
}

template <class S>
S relu_ref(const S& x) {
  return x > S(0) ? x : S(0);
}
template <class S>
S sigmoid_ref(const S& x) {
  using std::exp;
  return S(1) / (S(1) + exp(-x));
}

// Conv2d, channels-last, PyTorch weight layout [Co, C, k, k], no padding.
void check_conv(int batch, int C, int H, int W, int Co, int k, int s, bool relu, int threads_used, int tile = 0) {
  const Conv2dShape shape{C, Co, k, s, H, W};
  Random rng(7);
  Arrays inputs{random_vector(batch * shape.in_size(), rng), random_vector(shape.weight_size(), rng, -0.5, 0.5),
                random_vector(Co, rng, -0.2, 0.2)};
  auto reference = [=](const auto& in) {
    using S = typename std::decay_t<decltype(in)>::value_type::value_type;
    const int Ho = shape.out_height(), Wo = shape.out_width();
    std::vector<S> out(batch * shape.out_size());
    for (int b = 0; b < batch; ++b)
      for (int oh = 0; oh < Ho; ++oh)
        for (int ow = 0; ow < Wo; ++ow)
          for (int co = 0; co < Co; ++co) {
            S sum = in[2][co];
            for (int c = 0; c < C; ++c)
              for (int kh = 0; kh < k; ++kh)
                for (int kw = 0; kw < k; ++kw)
                  sum += in[1][((co * C + c) * k + kh) * k + kw] *
                         in[0][((b * H + oh * s + kh) * W + ow * s + kw) * C + c];
            out[((b * Ho + oh) * Wo + ow) * Co + co] = relu ? relu_ref(sum) : sum;
          }
    return out;
  };
  LayerRun run = [=](const Arrays& in, const std::vector<double>& dout, Arrays& grads) {
    set_threads(threads_used);
    Conv2d<double> conv("conv", shape, relu);
    if (tile) conv.set_tile(tile);
    conv.weight.value = in[1];
    conv.bias.value = in[2];
    conv.weight.grad = grads[1];
    conv.bias.grad = grads[2];
    std::vector<double> out(batch * shape.out_size());
    conv.forward(in[0].data(), out.data(), batch);
    conv.backward(in[0].data(), out.data(), dout.data(), grads[0].data(), batch);
    grads[1] = conv.weight.grad;
    grads[2] = conv.bias.grad;
    return out;
  };
  check_layer("conv2d", inputs, reference, run);
}

TEST(NnLayers, Conv2dStridedWithReLU) { check_conv(3, 3, 9, 11, 4, 3, 2, true, 2); }
TEST(NnLayers, Conv2dPaperKernelNoReLU) { check_conv(2, 2, 12, 12, 3, 8, 4, false, 2); }
TEST(NnLayers, Conv2dOneThread) { check_conv(2, 3, 8, 7, 5, 4, 2, true, 1); }
TEST(NnLayers, Conv2dStrideOne) { check_conv(2, 2, 6, 7, 3, 3, 1, true, 2); }
// Kernel 5 at stride 2 is padded to 6 (3 x 3 blocks); the image is not a whole number of blocks.
TEST(NnLayers, Conv2dStrideNotDividingTheKernel) { check_conv(2, 2, 12, 13, 3, 5, 2, true, 2); }
TEST(NnLayers, Conv2dStrideThreeOnARaggedImage) { check_conv(2, 3, 14, 16, 4, 6, 3, false, 1); }
TEST(NnLayers, Conv2dBatchSmallerThanThreadsSplitsPositions) { check_conv(1, 4, 10, 10, 3, 4, 2, true, 2); }
TEST(NnLayers, Conv2dInSmallTiles) { check_conv(3, 3, 11, 9, 4, 4, 2, true, 2, 5); }
TEST(NnLayers, Conv2dSplitPositionsInSmallTiles) { check_conv(1, 4, 10, 10, 3, 4, 2, false, 2, 2); }

TEST(NnLayers, Conv2dWithoutInputGradientStillAccumulatesWeights) {
  const Conv2dShape shape{2, 3, 3, 1, 5, 6};
  Conv2d<double> a("a", shape, true), b("b", shape, true);
  Random rng(3);
  for (auto* c : {&a, &b}) {
    Random r(5);
    for (double& v : c->weight.value) v = r.uniform(-1, 1);
  }
  std::vector<double> x = random_vector(2 * shape.in_size(), rng), dout = random_vector(2 * shape.out_size(), rng);
  std::vector<double> out(2 * shape.out_size()), dx(x.size(), 0.0);
  a.forward(x.data(), out.data(), 2);
  a.backward(x.data(), out.data(), dout.data(), nullptr, 2);
  b.forward(x.data(), out.data(), 2);
  b.backward(x.data(), out.data(), dout.data(), dx.data(), 2);
  EXPECT_EQ(a.weight.grad, b.weight.grad);
  EXPECT_EQ(a.bias.grad, b.bias.grad);
}

TEST(NnLayers, Linear) {
  for (bool relu : {false, true}) {
    const int B = 3, In = 7, Out = 5;
    Random rng(11);
    Arrays inputs{random_vector(B * In, rng), random_vector(Out * In, rng), random_vector(Out, rng)};
    auto reference = [=](const auto& in) {
      using S = typename std::decay_t<decltype(in)>::value_type::value_type;
      std::vector<S> y(B * Out);
      for (int b = 0; b < B; ++b)
        for (int o = 0; o < Out; ++o) {
          S sum = in[2][o];
          for (int i = 0; i < In; ++i) sum += in[1][o * In + i] * in[0][b * In + i];
          y[b * Out + o] = relu ? relu_ref(sum) : sum;
        }
      return y;
    };
    LayerRun run = [=](const Arrays& in, const std::vector<double>& dout, Arrays& grads) {
      Linear<double> l("fc", In, Out, relu);
      l.weight.value = in[1], l.bias.value = in[2], l.weight.grad = grads[1], l.bias.grad = grads[2];
      std::vector<double> y(B * Out);
      l.forward(in[0].data(), y.data(), B);
      l.backward(in[0].data(), y.data(), dout.data(), grads[0].data(), B);
      grads[1] = l.weight.grad, grads[2] = l.bias.grad;
      return y;
    };
    check_layer(relu ? "linear+relu" : "linear", inputs, reference, run);
  }
}

TEST(NnLayers, LinearLargeEnoughToSplitAcrossThreads) {
  set_threads(2);
  const int B = 4, In = 700, Out = 900;  // 2.5M multiply-adds: the threaded path
  Random rng(12);
  Arrays inputs{random_vector(B * In, rng), random_vector(Out * In, rng, -0.05, 0.05), random_vector(Out, rng)};
  Linear<double> l("fc", In, Out, true);
  l.weight.value = inputs[1], l.bias.value = inputs[2];
  std::vector<double> y(B * Out), dy = random_vector(B * Out, rng), dx(B * In, 0.5);
  l.forward(inputs[0].data(), y.data(), B);
  l.backward(inputs[0].data(), y.data(), dy.data(), dx.data(), B);
  // Spot checks against the definitions.
  for (int b : {0, 3})
    for (int o : {0, 450, 899}) {
      double s = inputs[2][o];
      for (int i = 0; i < In; ++i) s += inputs[1][o * In + i] * inputs[0][b * In + i];
      EXPECT_NEAR(y[b * Out + o], std::max(s, 0.0), 1e-12);
    }
  for (int o : {1, 451, 898})
    for (int i : {0, 699}) {
      double g = 0;
      for (int b = 0; b < B; ++b) g += (y[b * Out + o] > 0 ? dy[b * Out + o] : 0) * inputs[0][b * In + i];
      EXPECT_NEAR(l.weight.grad[o * In + i], g, 1e-12);
    }
  for (int i : {0, 350, 699}) {
    double g = 0.5;
    for (int o = 0; o < Out; ++o) g += (y[Out + o] > 0 ? dy[Out + o] : 0) * inputs[1][o * In + i];
    EXPECT_NEAR(dx[In + i], g, 1e-12);
  }
}

TEST(NnLayers, ReLU) {
  Random rng(13);
  Arrays inputs{random_vector(40, rng)};
  auto reference = [](const auto& in) {
    auto y = in[0];
    for (auto& v : y) v = relu_ref(v);
    return y;
  };
  LayerRun run = [](const Arrays& in, const std::vector<double>& dout, Arrays& grads) {
    std::vector<double> y(in[0].size());
    ReLU::forward(in[0].data(), y.data(), y.size());
    ReLU::backward(y.data(), dout.data(), grads[0].data(), y.size());
    return y;
  };
  check_layer("relu", inputs, reference, run);
}

TEST(NnLayers, Sigmoid) {
  Random rng(14);
  Arrays inputs{random_vector(30, rng, -4, 4)};
  auto reference = [](const auto& in) {
    auto y = in[0];
    for (auto& v : y) v = sigmoid_ref(v);
    return y;
  };
  LayerRun run = [](const Arrays& in, const std::vector<double>& dout, Arrays& grads) {
    std::vector<double> y(in[0].size());
    Sigmoid::forward(in[0].data(), y.data(), y.size());
    Sigmoid::backward(y.data(), dout.data(), grads[0].data(), y.size());
    return y;
  };
  check_layer("sigmoid", inputs, reference, run);
}

TEST(NnLayers, Softmax) {
  const int rows = 4, cols = 3;
  Random rng(15);
  Arrays inputs{random_vector(rows * cols, rng, -3, 3)};
  auto reference = [=](const auto& in) {
    using S = typename std::decay_t<decltype(in)>::value_type::value_type;
    using std::exp;
    std::vector<S> y(rows * cols);
    for (int r = 0; r < rows; ++r) {
      S z(0);
      for (int c = 0; c < cols; ++c) z += exp(in[0][r * cols + c]);
      for (int c = 0; c < cols; ++c) y[r * cols + c] = exp(in[0][r * cols + c]) / z;
    }
    return y;
  };
  LayerRun run = [=](const Arrays& in, const std::vector<double>& dout, Arrays& grads) {
    std::vector<double> y(rows * cols);
    Softmax::forward(in[0].data(), y.data(), rows, cols);
    Softmax::backward(y.data(), dout.data(), grads[0].data(), rows, cols);
    return y;
  };
  check_layer("softmax", inputs, reference, run);
}

TEST(NnLayers, Flatten) {
  const int B = 2, P = 6, C = 4;
  Random rng(16);
  Arrays inputs{random_vector(B * P * C, rng)};
  auto reference = [=](const auto& in) {
    auto y = in[0];
    for (int b = 0; b < B; ++b)
      for (int c = 0; c < C; ++c)
        for (int p = 0; p < P; ++p) y[(b * C + c) * P + p] = in[0][(b * P + p) * C + c];
    return y;
  };
  LayerRun run = [=](const Arrays& in, const std::vector<double>& dout, Arrays& grads) {
    std::vector<double> y(in[0].size());
    Flatten::forward(in[0].data(), y.data(), B, P, C);
    Flatten::backward(dout.data(), grads[0].data(), B, P, C);
    return y;
  };
  check_layer("flatten", inputs, reference, run);
}

TEST(NnLayers, GatedAttention) {
  const int B = 3, C = 4, P = 5;
  Random rng(17);
  Arrays inputs{random_vector(B * C * P, rng), random_vector(B * C, rng, 0, 1)};
  auto reference = [=](const auto& in) {
    auto y = in[0];
    for (int b = 0; b < B; ++b)
      for (int c = 0; c < C; ++c)
        for (int p = 0; p < P; ++p) y[(b * C + c) * P + p] = in[0][(b * C + c) * P + p] * in[1][b * C + c];
    return y;
  };
  LayerRun run = [=](const Arrays& in, const std::vector<double>& dout, Arrays& grads) {
    std::vector<double> y(in[0].size());
    GatedAttention::forward(in[0].data(), in[1].data(), y.data(), B, C, P);
    GatedAttention::backward(in[0].data(), in[1].data(), dout.data(), grads[0].data(), grads[1].data(), B, C, P);
    return y;
  };
  check_layer("gated attention", inputs, reference, run);
}

TEST(NnLayers, Concat) {
  const int B = 3, Na = 4, Nb = 2;
  Random rng(18);
  Arrays inputs{random_vector(B * Na, rng), random_vector(B * Nb, rng)};
  auto reference = [=](const auto& in) {
    using S = typename std::decay_t<decltype(in)>::value_type::value_type;
    std::vector<S> y;
    for (int b = 0; b < B; ++b) {
      for (int i = 0; i < Na; ++i) y.push_back(in[0][b * Na + i]);
      for (int i = 0; i < Nb; ++i) y.push_back(in[1][b * Nb + i]);
    }
    return y;
  };
  LayerRun run = [=](const Arrays& in, const std::vector<double>& dout, Arrays& grads) {
    std::vector<double> y(B * (Na + Nb));
    Concat::forward(in[0].data(), Na, in[1].data(), Nb, y.data(), B);
    Concat::backward(dout.data(), grads[0].data(), Na, grads[1].data(), Nb, B);
    return y;
  };
  check_layer("concat", inputs, reference, run);
}

TEST(NnLayers, Embedding) {
  const int V = 6, D = 3;
  const std::vector<int> tokens{2, 0, 2, 5, 1};  // a repeated word accumulates twice
  Random rng(19);
  Arrays inputs{random_vector(V * D, rng)};
  auto reference = [=](const auto& in) {
    using S = typename std::decay_t<decltype(in)>::value_type::value_type;
    std::vector<S> y;
    for (int t : tokens)
      for (int d = 0; d < D; ++d) y.push_back(in[0][t * D + d]);
    return y;
  };
  LayerRun run = [=](const Arrays& in, const std::vector<double>& dout, Arrays& grads) {
    Embedding<double> e("embedding", V, D);
    e.weight.value = in[0], e.weight.grad = grads[0];
    std::vector<double> y(tokens.size() * D);
    e.forward(tokens.data(), static_cast<int>(tokens.size()), y.data());
    e.backward(tokens.data(), static_cast<int>(tokens.size()), dout.data());
    grads[0] = e.weight.grad;
    return y;
  };
  check_layer("embedding", inputs, reference, run);
}

TEST(NnLayers, EmbeddingRejectsUnknownToken) {
  Embedding<float> e("embedding", 17, 4);
  std::vector<float> y(8);
  const int bad[] = {3, 17};
  try {
    e.forward(bad, 2, y.data());
    FAIL() << "no error for token 17";
  } catch (const std::runtime_error& err) {
    EXPECT_NE(std::string(err.what()).find("token id 17"), std::string::npos) << err.what();
  }
}

// Sequences one after another (rows of x and of the states), each from h0 = 0.
void check_gru(const std::vector<int>& lengths) {
  const int In = 3, H = 5;
  int N = 0;
  for (int L : lengths) N += L;
  Random rng(20);
  const double bound = 1 / std::sqrt(double(H));
  Arrays inputs{random_vector(N * In, rng), random_vector(3 * H * In, rng, -bound, bound),
                random_vector(3 * H * H, rng, -bound, bound), random_vector(3 * H, rng, -bound, bound),
                random_vector(3 * H, rng, -bound, bound)};
  // PyTorch's nn.GRU equations, written out independently, one sequence at a time.
  auto reference = [=](const auto& in) {
    using S = typename std::decay_t<decltype(in)>::value_type::value_type;
    using std::tanh;
    const auto &x = in[0], &wih = in[1], &whh = in[2], &bih = in[3], &bhh = in[4];
    std::vector<S> all;
    int row = 0;
    for (int L : lengths) {
      std::vector<S> h(H, S(0));
      for (int t = 0; t < L; ++t, ++row) {
        std::vector<S> gi(3 * H), gh(3 * H), next(H);
        for (int g = 0; g < 3 * H; ++g) {
          gi[g] = bih[g];
          gh[g] = bhh[g];
          for (int i = 0; i < In; ++i) gi[g] += wih[g * In + i] * x[row * In + i];
          for (int j = 0; j < H; ++j) gh[g] += whh[g * H + j] * h[j];
        }
        for (int j = 0; j < H; ++j) {
          const S r = sigmoid_ref(gi[j] + gh[j]);
          const S z = sigmoid_ref(gi[H + j] + gh[H + j]);
          const S n = tanh(gi[2 * H + j] + r * gh[2 * H + j]);
          next[j] = (S(1) - z) * n + z * h[j];
        }
        h = next;
        all.insert(all.end(), h.begin(), h.end());
      }
    }
    return all;  // every step's state [N, H]
  };
  LayerRun run = [=](const Arrays& in, const std::vector<double>& dout, Arrays& grads) {
    GRU<double> gru("gru", In, H);
    gru.weight_ih.value = in[1], gru.weight_hh.value = in[2], gru.bias_ih.value = in[3], gru.bias_hh.value = in[4];
    gru.weight_ih.grad = grads[1], gru.weight_hh.grad = grads[2], gru.bias_ih.grad = grads[3], gru.bias_hh.grad = grads[4];
    std::vector<double> h(N * H), cache(gru.cache_size(N));
    gru.forward(in[0].data(), lengths, h.data(), cache.data());
    gru.backward(in[0].data(), lengths, h.data(), cache.data(), dout.data(), grads[0].data());
    grads[1] = gru.weight_ih.grad, grads[2] = gru.weight_hh.grad, grads[3] = gru.bias_ih.grad, grads[4] = gru.bias_hh.grad;
    return h;
  };
  check_layer("gru", inputs, reference, run);
}

TEST(NnLayers, GRUBackpropThroughTime) { check_gru({4}); }
// Unsorted lengths with ties: the sequences advance in step, the shorter ones stopping early.
TEST(NnLayers, GRUSequencesOfDifferentLengthsAtOnce) { check_gru({2, 4, 1, 4, 3}); }

TEST(NnLayers, GRURejectsAnEmptySequence) {
  GRU<double> gru("gru", 3, 5);
  std::vector<double> x(6), h(10), cache(gru.cache_size(2));
  EXPECT_THROW(gru.forward(x.data(), {2, 0}, h.data(), cache.data()), std::runtime_error);
}

TEST(NnLayers, GRUNamesFollowPyTorch) {
  GRU<float> gru("gru", 32, 256);
  EXPECT_EQ(gru.weight_ih.name, "gru.weight_ih_l0");
  EXPECT_EQ(gru.weight_ih.shape, (std::vector<int>{768, 32}));
  EXPECT_EQ(gru.weight_hh.shape, (std::vector<int>{768, 256}));
  EXPECT_EQ(gru.bias_hh.name, "gru.bias_hh_l0");
}

// The LSTM cell over `steps` steps of a batch, backprop through time with the test carrying
// dL/dh and dL/dc from each step to the one before as the recurrent network does. The output
// is every step's h and c, so both carry a gradient from every step. With `initial`, h0 and
// c0 are inputs too (their gradients are what the first step carries back); without, the
// cell starts from its zero state (null h, c).
void check_lstm(int steps, int batch, bool initial) {
  const int In = 3, H = 4;
  Random rng(24);
  const double bound = 1 / std::sqrt(double(H));
  Arrays inputs{random_vector(steps * batch * In, rng, -2, 2), random_vector(4 * H * In, rng, -bound, bound),
                random_vector(4 * H * H, rng, -bound, bound), random_vector(4 * H, rng, -bound, bound),
                random_vector(4 * H, rng, -bound, bound)};
  if (initial) {
    inputs.push_back(random_vector(batch * H, rng));
    inputs.push_back(random_vector(batch * H, rng));
  }
  // PyTorch's nn.LSTMCell equations, written out independently.
  auto reference = [=](const auto& in) {
    using S = typename std::decay_t<decltype(in)>::value_type::value_type;
    using std::tanh;
    const auto &x = in[0], &wih = in[1], &whh = in[2], &bih = in[3], &bhh = in[4];
    std::vector<S> h(batch * H, S(0)), c(batch * H, S(0)), out;
    if (initial) h = in[5], c = in[6];
    for (int t = 0; t < steps; ++t) {
      std::vector<S> hn(batch * H), cn(batch * H);
      for (int b = 0; b < batch; ++b)
        for (int j = 0; j < H; ++j) {
          S a[4];
          for (int q = 0; q < 4; ++q) {
            const int g = q * H + j;
            a[q] = bih[g] + bhh[g];
            for (int i = 0; i < In; ++i) a[q] += wih[g * In + i] * x[(t * batch + b) * In + i];
            for (int k = 0; k < H; ++k) a[q] += whh[g * H + k] * h[b * H + k];
          }
          const S ig = sigmoid_ref(a[0]), fg = sigmoid_ref(a[1]), gg = tanh(a[2]), og = sigmoid_ref(a[3]);
          cn[b * H + j] = fg * c[b * H + j] + ig * gg;
          hn[b * H + j] = og * tanh(cn[b * H + j]);
        }
      h = hn, c = cn;
      out.insert(out.end(), h.begin(), h.end());
      out.insert(out.end(), c.begin(), c.end());
    }
    return out;  // per step: h [B, H], then c [B, H]
  };
  LayerRun run = [=](const Arrays& in, const std::vector<double>& dout, Arrays& grads) {
    LSTMCell<double> cell("lstm", In, H);
    cell.weight_ih.value = in[1], cell.weight_hh.value = in[2], cell.bias_ih.value = in[3], cell.bias_hh.value = in[4];
    cell.weight_ih.grad = grads[1], cell.weight_hh.grad = grads[2], cell.bias_ih.grad = grads[3], cell.bias_hh.grad = grads[4];
    const size_t BH = static_cast<size_t>(batch) * H;
    std::vector<double> hs(steps * BH), cs(steps * BH), cache(steps * cell.cache_size(batch)), out;
    auto h_before = [&](int t) { return t ? hs.data() + (t - 1) * BH : initial ? in[5].data() : nullptr; };
    auto c_before = [&](int t) { return t ? cs.data() + (t - 1) * BH : initial ? in[6].data() : nullptr; };
    for (int t = 0; t < steps; ++t) {
      cell.forward(in[0].data() + t * batch * In, h_before(t), c_before(t), hs.data() + t * BH, cs.data() + t * BH,
                   cache.data() + t * cell.cache_size(batch), batch);
      out.insert(out.end(), hs.begin() + t * BH, hs.begin() + (t + 1) * BH);
      out.insert(out.end(), cs.begin() + t * BH, cs.begin() + (t + 1) * BH);
    }
    std::vector<double> carry_h(BH, 0.0), carry_c(BH, 0.0);  // from step t + 1 (none after the last)
    for (int t = steps - 1; t >= 0; --t) {
      std::vector<double> dh(BH), dc(BH);
      for (size_t e = 0; e < BH; ++e) {
        dh[e] = dout[2 * t * BH + e] + carry_h[e];
        dc[e] = dout[(2 * t + 1) * BH + e] + carry_c[e];
      }
      std::fill(carry_h.begin(), carry_h.end(), 0.0);
      std::fill(carry_c.begin(), carry_c.end(), 0.0);
      double* to_h = t ? carry_h.data() : initial ? grads[5].data() : nullptr;
      double* to_c = t ? carry_c.data() : initial ? grads[6].data() : nullptr;
      cell.backward(in[0].data() + t * batch * In, h_before(t), c_before(t), cache.data() + t * cell.cache_size(batch),
                    dh.data(), dc.data(), grads[0].data() + t * batch * In, to_h, to_c, batch);
    }
    grads[1] = cell.weight_ih.grad, grads[2] = cell.weight_hh.grad, grads[3] = cell.bias_ih.grad, grads[4] = cell.bias_hh.grad;
    return out;
  };
  check_layer("lstm", inputs, reference, run);
}

TEST(NnLayers, LSTMCellOneStepFromTheZeroState) { check_lstm(1, 2, false); }
TEST(NnLayers, LSTMCellOneStepFromAGivenState) { check_lstm(1, 3, true); }
TEST(NnLayers, LSTMCellBackpropThroughThreeSteps) { check_lstm(3, 2, true); }
TEST(NnLayers, LSTMCellBackpropThroughTwoStepsFromZero) { check_lstm(2, 3, false); }

TEST(NnLayers, LSTMCellNamesFollowPyTorch) {
  LSTMCell<float> cell("lstm", 256, 256);
  EXPECT_EQ(cell.weight_ih.name, "lstm.weight_ih");
  EXPECT_EQ(cell.weight_ih.shape, (std::vector<int>{1024, 256}));
  EXPECT_EQ(cell.weight_hh.name, "lstm.weight_hh");
  EXPECT_EQ(cell.weight_hh.shape, (std::vector<int>{1024, 256}));
  EXPECT_EQ(cell.bias_ih.name, "lstm.bias_ih");
  EXPECT_EQ(cell.bias_hh.shape, (std::vector<int>{1024}));
}

// The recurrent network's time embedding at its own shape (31 steps x 32): rows picked by the
// step index, a step used twice accumulates twice, the last index (30) is the table's last row.
TEST(NnLayers, TimeEmbedding) {
  const int V = 31, D = 32;
  const std::vector<int> steps{0, 1, 2, 0, 1, 30, 29, 2};
  Random rng(25);
  Arrays inputs{random_vector(V * D, rng)};
  auto reference = [=](const auto& in) {
    using S = typename std::decay_t<decltype(in)>::value_type::value_type;
    std::vector<S> y;
    for (int t : steps)
      for (int d = 0; d < D; ++d) y.push_back(in[0][t * D + d]);
    return y;
  };
  LayerRun run = [=](const Arrays& in, const std::vector<double>& dout, Arrays& grads) {
    Embedding<double> e("time_emb_layer", V, D);
    e.weight.value = in[0], e.weight.grad = grads[0];
    std::vector<double> y(steps.size() * D);
    e.forward(steps.data(), static_cast<int>(steps.size()), y.data());
    e.backward(steps.data(), static_cast<int>(steps.size()), dout.data());
    grads[0] = e.weight.grad;
    return y;
  };
  check_layer("time embedding", inputs, reference, run);
}

// The float instantiation (what trains) agrees with the double one on the same numbers.
TEST(NnLayers, Conv2dGradientsDoNotDependOnTheThreadCount) {
  const Conv2dShape shape{16, 8, 4, 2, 14, 18};
  Random rng(22);
  std::vector<float> x(5 * shape.in_size()), dy(5 * shape.out_size());
  for (float& v : x) v = float(rng.uniform(-1, 1));
  for (float& v : dy) v = float(rng.uniform(-1, 1));
  std::vector<std::vector<float>> grads;
  for (int t : {1, 2}) {
    set_threads(t);
    Conv2d<float> conv("c", shape, true);
    Random w(23);
    for (float& v : conv.weight.value) v = float(w.uniform(-0.3, 0.3));
    std::vector<float> y(dy.size()), dx(x.size(), 0.f);
    conv.forward(x.data(), y.data(), 5);
    conv.backward(x.data(), y.data(), dy.data(), dx.data(), 5);
    grads.push_back(conv.weight.grad);
    grads.push_back(dx);
  }
  EXPECT_EQ(grads[0], grads[2]);
  EXPECT_EQ(grads[1], grads[3]);
}

TEST(NnLayers, Conv2dTileKeepsAnOutputBlockInCache) {
  EXPECT_EQ(Conv2d<float>("conv1", {3, 128, 8, 4, 168, 300}, true).tile(), 1008);  // 504 KB of outputs
  EXPECT_EQ(Conv2d<float>("conv2", {128, 64, 4, 2, 41, 74}, true).tile(), 702);    // every position
  Conv2d<float> c("c", {2, 3, 3, 1, 5, 6}, true);
  EXPECT_THROW(c.set_tile(0), std::runtime_error);
}

TEST(NnLayers, FloatConvMatchesDouble) {
  set_threads(2);
  const Conv2dShape shape{3, 8, 8, 4, 20, 24};
  Conv2d<float> cf("c", shape, true);
  Conv2d<double> cd("c", shape, true);
  Random rng(21);
  for (size_t i = 0; i < cf.weight.size(); ++i) cd.weight.value[i] = cf.weight.value[i] = float(rng.uniform(-0.2, 0.2));
  std::vector<float> xf(2 * shape.in_size()), yf(2 * shape.out_size()), dyf(yf.size()), dxf(xf.size(), 0.f);
  for (float& v : xf) v = float(rng.uniform());
  for (float& v : dyf) v = float(rng.uniform(-1, 1));
  std::vector<double> xd(xf.begin(), xf.end()), yd(yf.size()), dyd(dyf.begin(), dyf.end()), dxd(xd.size(), 0.0);
  cf.forward(xf.data(), yf.data(), 2);
  cd.forward(xd.data(), yd.data(), 2);
  cf.backward(xf.data(), yf.data(), dyf.data(), dxf.data(), 2);
  cd.backward(xd.data(), yd.data(), dyd.data(), dxd.data(), 2);
  for (size_t i = 0; i < yf.size(); ++i) ASSERT_NEAR(yf[i], yd[i], 1e-5);
  for (size_t i = 0; i < cf.weight.size(); ++i) ASSERT_NEAR(cf.weight.grad[i], cd.weight.grad[i], 1e-4 * (1 + std::fabs(cd.weight.grad[i])));
  for (size_t i = 0; i < dxf.size(); ++i) ASSERT_NEAR(dxf[i], dxd[i], 1e-5);
}

}  // namespace
}  // namespace raygate::train::nn
